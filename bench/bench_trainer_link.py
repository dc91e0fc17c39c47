"""Trainer link benchmark: what a smart trainer adds to the 1 kHz loop's tick work.

Run ``python bench/bench_trainer_link.py [--steps 50000] [--interleaved-rounds 9] [--serve
[--seconds 20] [--rounds 2]]``. Target (issue 12): the trainer adds no more than 5 us to the
p99 of the engine's tick work (the link runs in the server process; the engine only takes its
samples off the channel and computes the drive).

Two measurements:

1. **Interleaved, in one process** (the figure for the target): three engines on the built-in
   demo with the same automatic rider: a baseline without a trainer (the rider pedals its
   150 W), its identical twin (their difference is the measurement's noise floor), and one
   driven by a trainer (its drive fed a sample every 100 steps, a 10 Hz trainer at 1 kHz,
   through the engine's own channel handler, of the same power at the wheel: all ride the
   same road at the same speed). Their steps interleave, the order rotating every step, each
   timed, in ``--interleaved-rounds`` rounds (9) of ``--steps`` (50,000) each: the
   p50/p99/p99.9 of each engine in each round; the median over the rounds of the p99
   differences from the baseline, with their interquartile range and range, and the
   differences of the pooled p99s; the load average before and after. Interleaving cancels
   the machine's load, which swamps a few microseconds in any sequential comparison; the
   median of several rounds' p99s is robust to the one round a burst of load lands in, where
   one p99 of one long run is not; the twin says how far apart two identical loops come out.
2. **End to end** (``--serve``): ``velosim serve --automatic`` for ``--seconds``, without and
   with ``--trainer dircon://`` to the software trainer (a separate process), alternately;
   the engine's tick-work p99 from its final statistics. On a loaded machine these vary by
   far more than the trainer's cost.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(seconds: float, trainer: str | None) -> dict:
    cmd = [sys.executable, "-m", "velosim", "serve", "--automatic", "--duration", str(seconds),
           "--http", "127.0.0.1:0", "--udp", "127.0.0.1:0", "--no-log", "--json", "--quiet"]
    if trainer:
        cmd += ["--trainer", trainer]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 300)
    if out.returncode != 0:
        raise SystemExit(out.stderr)
    return json.loads(out.stdout)


def _spread(x) -> str:
    import numpy as np

    q1, q3 = np.percentile(x, (25, 75))
    return (f"median {np.median(x):+.2f} us (interquartile {q1:+.2f} to {q3:+.2f}, range "
            f"{np.min(x):+.2f} to {np.max(x):+.2f})")


def interleaved(n: int = 50_000, rounds: int = 9, rt_priority: int = 10) -> None:
    import gc
    import os
    import timeit

    import numpy as np

    if rt_priority:
        # as `velosim serve --rt-priority` does for a rig: no other process preempts the steps
        # (Linux keeps 5 % of each CPU for the rest); refused without the privilege
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            print(f"SCHED_FIFO priority {rt_priority}")
        except (OSError, AttributeError) as exc:
            print(f"normal priority ({exc}): preemptions will dominate the p99")

    from velosim.realtime.channel import Channel, channel_pair
    from velosim.realtime.config import EngineConfig
    from velosim.realtime.engine import Engine
    from velosim.scenario.schema import load_scenario

    keep = []  # the channels' other ends, kept open

    def engine(trainer: bool) -> Engine:
        a, b = channel_pair()
        keep.append(b)
        e = Engine(EngineConfig(udp_port=0, automatic=True, trainer=trainer), Channel(a))
        e._warm_up()
        return e

    # two baselines (the second measures the noise floor: two identical engines differ by
    # that much) and one engine driven by the trainer
    base, twin, drive = engine(False), engine(False), engine(True)
    # the trainer's power at the wheel is the baseline rider's: the demo's 150 W at the crank
    # times the chain's efficiency, so that all ride the same road at the same speed and
    # differ only in where the drive comes from
    crank_power = load_scenario(None).rider.settings["power"]
    wheel_power = crank_power * drive.sim.model.longitudinal.chain_efficiency
    sample = {"fresh": True, "power": wheel_power, "cadence": 90.0, "speed": 8.0,
              "heart_rate": None}
    clock = time.perf_counter_ns

    def timed(e: Engine, i: int) -> int:
        t0 = clock()
        if e is drive and i % 100 == 0:  # what _read_channel does with a "trainer" message
            drive.trainer.update(sample, t0)
        e._step(False, t0)
        return clock() - t0

    order = [base, twin, drive]

    def one_round() -> np.ndarray:
        times = np.empty((3, n), dtype=np.int64)
        for i in range(n):
            # the order rotates every step: each engine is first, second and third as often
            for k in range(3):
                e = order[(i + k) % 3]
                times[order.index(e), i] = timed(e, i)
            if i % 20_000 == 0:  # start the ride again before the demo route ends
                for e in order:
                    e.sim.reset()
        return times

    # as Engine.run does before its loop: what was allocated so far is never scanned again
    gc.collect()
    gc.freeze()
    d = drive.trainer
    k = 200_000
    per_torque = timeit.timeit(lambda: d.crank_torque(7.0, d.rx_ns), number=k) / k * 1e6
    per_update = timeit.timeit(lambda: d.update(sample, d.rx_ns), number=k // 10) / (k // 10) * 1e6
    print(f"the trainer's own work: crank torque {per_torque:.3f} us a step, a sample "
          f"{per_update:.3f} us (at 10 Hz: {per_update / 100:.4f} us a step)")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    qs = (50, 99, 99.9)
    per_round, pooled = [], []
    for r in range(rounds):
        times = one_round()
        pooled.append(times)
        p = np.percentile(times, qs, axis=1).T / 1e3  # (engine, quantile)
        per_round.append(p)
        q = ["/".join(f"{x:.2f}" for x in row) for row in p]
        print(f"round {r + 1}/{rounds}, {n} steps each (us, p50/p99/p99.9): baseline {q[0]}, "
              f"twin {q[1]}, trainer {q[2]}; p99 trainer {p[2, 1] - p[0, 1]:+.2f}, twin "
              f"{p[1, 1] - p[0, 1]:+.2f}", flush=True)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    p = np.array(per_round)
    allp = np.percentile(np.concatenate(pooled, axis=1), qs, axis=1).T / 1e3
    print(f"p99 added by the trainer: {_spread(p[:, 2, 1] - p[:, 0, 1])} over {rounds} rounds; "
          f"pooled {allp[2, 1] - allp[0, 1]:+.2f} us")
    print(f"p99 of an identical twin (the noise floor): {_spread(p[:, 1, 1] - p[:, 0, 1])}; "
          f"pooled {allp[1, 1] - allp[0, 1]:+.2f} us")
    print(f"p50 added by the trainer: {_spread(p[:, 2, 0] - p[:, 0, 0])}; twin "
          f"{_spread(p[:, 1, 0] - p[:, 0, 0])}")
    print(f"target: the trainer adds <= 5 us at p99; speeds {base.outputs['speed']:.2f} m/s "
          f"(rider, {crank_power:g} W at the crank) and {drive.outputs['speed']:.2f} m/s "
          f"(trainer, {wheel_power:.1f} W at the wheel)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--serve", action="store_true", help="Also the end-to-end runs.")
    ap.add_argument("--rt-priority", type=int, default=10,
                    help="SCHED_FIFO priority of the interleaved measurement (0: normal).")
    ap.add_argument("--steps", type=int, default=50_000,
                    help="Interleaved steps of each engine in a round.")
    ap.add_argument("--interleaved-rounds", type=int, default=9,
                    help="Rounds of the interleaved measurement (the median of their p99s).")
    args = ap.parse_args()
    interleaved(args.steps, args.interleaved_rounds, args.rt_priority)
    if not args.serve:
        return
    port = free_port()
    emu = subprocess.Popen([sys.executable, "-m", "velosim", "trainer", "emulate", "--listen",
                            f"127.0.0.1:{port}", "--notify-hz", "10", "--quiet"],
                           stderr=subprocess.DEVNULL)
    time.sleep(3.0)
    rows = []
    try:
        for _ in range(args.rounds):
            for label, url in (("no trainer", None), ("trainer", f"dircon://127.0.0.1:{port}")):
                st = serve(args.seconds, url)
                hist = st.get("work_us_p99")
                rows.append((label, st["work_us_mean"], hist, st["pacing"]["lateness_p99_us"],
                             st.get("trainer_drive", {}).get("samples", 0)))
                print(f"{label:<11} tick work mean {st['work_us_mean']:6.1f} us, p99 "
                      f"{hist:6.1f} us; lateness p99 {st['pacing']['lateness_p99_us']:7.0f} us; "
                      f"trainer samples {rows[-1][4]}", flush=True)
    finally:
        emu.terminate()
        emu.wait()
    base = [r[2] for r in rows if r[0] == "no trainer"]
    with_trainer = [r[2] for r in rows if r[0] == "trainer"]
    added = min(with_trainer) - min(base)
    print(f"tick work p99: {min(base):.1f} us without, {min(with_trainer):.1f} us with the "
          f"trainer (best of {args.rounds}): the trainer adds {added:+.1f} us; target <= 5 us")


if __name__ == "__main__":
    main()

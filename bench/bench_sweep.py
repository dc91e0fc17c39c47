"""``velosim sweep`` at scale: wall time and scaling, designs/s per kind, the driver's memory.

Run: python bench/bench_sweep.py [--designs 100000] [--memory-designs 1000000] [--quick]

1. A 100,000-design stability sweep (the benchmark over trail x steer-axis tilt) on a local
   Dask cluster of 1 and of 2 worker processes, the cluster started (and its workers warmed
   up) before the clock starts, the best of 3 sweeps; scaling = t(1 worker) / t(2 workers)
   (target >= 1.7 on 2 cores), and the same designs one by one through the single-design path
   (`critical_speeds`, timed on a sample) as the baseline.
2. designs/s of a comfort sweep (ISO 2631-1 on cobblestone, 10 s evaluated per design) and of
   a ride sweep (the demo scenario, 10 s per design), 2 workers.
3. The driver's peak resident memory for a 10^6-design stability sweep (target <= 500 MB): the
   driver runs in its own process with 2 workers and reports its own ru_maxrss (the workers
   are other processes).

The machine these run on may be shared: the figures are wall times under whatever load there
is, and the script prints the load average beside them.
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

STABILITY = {"kind": "stability", "bicycle": "benchmark", "vary": {
    "c": {"start": -0.02, "stop": 0.2, "num": 400},
    "lam": {"start": 0.05, "stop": 1.0, "num": 250}}}


def _stability(n: int) -> dict:
    side_c = int(np.ceil(np.sqrt(n * 1.6)))
    side_l = int(np.ceil(n / side_c))
    return {**STABILITY, "vary": {"c": {**STABILITY["vary"]["c"], "num": side_c},
                                  "lam": {**STABILITY["vary"]["lam"], "num": side_l}}}


def _cluster(workers: int):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster, set_as_default=False)
    client.wait_for_workers(workers)
    return cluster, client


def _timed_sweep(spec, client, tmp: Path, name: str) -> tuple[float, int]:
    from velosim.sweep import sweep

    t0 = time.perf_counter()
    report = sweep(spec, tmp / name, client=client)
    return time.perf_counter() - t0, report.n_designs


def scaling(n: int, tmp: Path) -> None:
    from velosim.params import load_bicycle
    from velosim.stability import critical_speeds
    from velosim.sweep import sweep

    spec = _stability(n)
    warm = _stability(2000)
    times = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        cluster, client = _cluster(workers)
        startup = time.perf_counter() - t0
        try:
            # imports and Numba caches on every worker (small chunks, so each gets some)
            sweep(warm, tmp / f"warm-{workers}", client=client, chunk_size=100)
            runs = [_timed_sweep(spec, client, tmp, f"run-{workers}-{k}") for k in range(3)]
            times[workers], designs = min(runs)    # the best of 3: the least disturbed
        finally:
            client.close()
            cluster.close()
        print(f"  {workers} worker{'s' if workers > 1 else ' '}: {designs:,} designs in "
              f"{times[workers]:6.2f} s = {designs / times[workers]:9,.0f} designs/s "
              f"(cluster start-up {startup:.1f} s, not counted)")
    base = load_bicycle("benchmark")
    t0 = time.perf_counter()
    for c in np.linspace(0.0, 0.15, 20):
        critical_speeds(base.replace(c=float(c)))
    one = (time.perf_counter() - t0) / 20
    print(f"  scaling 1 -> 2 workers: {times[1] / times[2]:.2f}x (target >= 1.7 on 2 cores)")
    print(f"  baseline, critical_speeds one design after another: {one * 1e3:.1f} ms/design, "
          f"{one * designs:,.0f} s for these designs ({one * designs / times[2]:,.0f}x the "
          "2-worker sweep)")


def rides(tmp: Path, quick: bool) -> None:
    from velosim.sweep import sweep

    comfort = {"kind": "comfort", "comfort": {"road": "cobblestone", "duration": 10.0},
               "vary": {"speed": {"start": 2.0, "stop": 9.0, "num": 8 if quick else 16},
                        "k3": {"start": 80000.0, "stop": 200000.0, "num": 4}}}
    ride = {"kind": "ride", "ride": {"scenario": "demo"},
            "vary": {"duration": {"values": [10.0]},
                     "rider.target_speed": {"start": 4.0, "stop": 8.0, "num": 4 if quick else 8}}}
    cluster, client = _cluster(2)
    try:
        sweep({**comfort, "vary": {"speed": {"values": [3.0, 4.0]}}}, tmp / "cw", client=client)
        sweep({**ride, "vary": {"duration": {"values": [1.0, 2.0]}}}, tmp / "rw", client=client)
        for label, spec in (("comfort (cobblestone, 10 s each)", comfort),
                            ("ride (demo scenario, 10 s each)", ride)):
            t, n = _timed_sweep(spec, client, tmp, label.split()[0])
            print(f"  {label:<34} {n:4d} designs in {t:6.2f} s = {n / t:7.2f} designs/s")
    finally:
        client.close()
        cluster.close()


DRIVER = textwrap.dedent("""
    import resource, sys, time
    from velosim.sweep import sweep
    if __name__ == "__main__":
        n_c, n_l, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
        spec = {"kind": "stability", "vary": {
            "c": {"start": -0.02, "stop": 0.2, "num": n_c},
            "lam": {"start": 0.05, "stop": 1.0, "num": n_l}}}
        t0 = time.perf_counter()
        report = sweep(spec, out, workers=2)
        t = time.perf_counter() - t0
        print(report.n_designs, t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
""")


def driver_memory(n: int, tmp: Path) -> None:
    spec = _stability(n)["vary"]
    script = tmp / "driver.py"
    script.write_text(DRIVER)
    done = subprocess.run([sys.executable, str(script), str(spec["c"]["num"]),
                           str(spec["lam"]["num"]), str(tmp / "million")],
                          capture_output=True, text=True, check=True)
    designs, wall, rss_kb = done.stdout.split()
    size = sum(f.stat().st_size for f in (tmp / "million").glob("*.parquet"))
    print(f"  {int(designs):,} designs in {float(wall):.1f} s (2 workers, cluster start-up "
          f"included): driver peak RSS {int(rss_kb) / 1024:.0f} MB (target <= 500 MB); "
          f"dataset {size / 1e6:.1f} MB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--designs", type=int, default=100_000)
    parser.add_argument("--memory-designs", type=int, default=1_000_000)
    parser.add_argument("--quick", action="store_true", help="smaller comfort/ride sweeps")
    parser.add_argument("--skip-memory", action="store_true")
    parser.add_argument("--only-memory", action="store_true")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="velosim-bench-sweep-") as name:
        tmp = Path(name)
        if not args.only_memory:
            print("stability sweep, benchmark over trail x steer-axis tilt (local cluster):")
            scaling(args.designs, tmp)
            print("comfort and ride sweeps, 2 workers:")
            rides(tmp, args.quick)
        if not args.skip_memory:
            print(f"driver memory, {args.memory_designs:,}-design stability sweep:")
            driver_memory(args.memory_designs, tmp)
    print(f"load average {os.getloadavg()[0]:.1f}; own peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()

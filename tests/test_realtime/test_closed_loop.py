"""The whole loop in real time over UDP: virtual rig -> packets -> engine -> motor commands.

The test process plays the hardware with velosim's VirtualRig (roller, handlebar, motors,
sensors), paced at 1 kHz: each period it applies the rider's torque and the latest motor
commands from the engine's OUTPUTS packets, and sends its sensors as a RIG_INPUTS packet. The
pedal-resistance motor must make the rig's roller turn as the virtual bicycle's rear wheel
(paper Sec. 4.2), although the commands now travel through sockets and another process.
"""

from __future__ import annotations

import gc
import time

import numpy as np
from rt_support import RigClient, engine_run, realtime_priority

from velosim.realtime.pacer import Pacer
from velosim.realtime.protocol import OUT_FLAG_RIG_ACTIVE
from velosim.rig import VirtualRig
from velosim.simulator import Simulator

DT = 1e-3


def test_virtual_rig_over_udp_turns_with_the_virtual_bicycle(simulator):
    reference = Simulator.from_scenario(None)  # the same demo: its rig and wheel radius
    r_wheel = reference.model.bicycle.rR
    rig = VirtualRig(reference.rig_params, seed=3)
    rig.step(DT, 0.0, 0.0, 0.0, 0.0, 0.0)  # first call before the clock runs (compiles)
    # SCHED_FIFO for the engine where the system allows it (else normal priority): the
    # estimators differentiate the encoder, so a preempted loop shows as torque spikes. A
    # generous watchdog: the watchdog is tested elsewhere; here a held-up test process must
    # not switch the engine to the keyboard rider.
    with engine_run(simulator=simulator, rate_hz=1.0 / DT, watchdog_s=0.5,
                    rt_priority=10) as run:
        client = RigClient(run.udp)
        client.send_rider()
        client.collect_for(0.2)
        cmd = (0.0, 0.0)
        pacer = Pacer(1.0 / DT)
        rows = []
        k = 0
        # the rig's controller is real-time hardware: paced like it where the system allows,
        # and without the garbage collector's pauses (the engine's loop freezes its heap too;
        # a test process that ran a thousand tests before has a big one to walk)
        gc.collect()
        gc.freeze()
        gc.disable()
        try:
            with realtime_priority(10):
                client.drain()
                rig.reset(wheel_rate=client.outputs[-1]["speed"] / r_wheel)  # the bicycle's speed
                pacer.start()
                t0 = time.monotonic()
                while time.monotonic() - t0 < 3.0:
                    # hardware lives in physical time: if this process was held up, the rig ran on
                    for _ in range(pacer.wait()):
                        # the rider pedals against the resistance at this speed, a surge after 1 s
                        pedal = 4.0 + (8.0 if 1.0 < k * DT < 2.0 else 0.0)
                        meas = rig.step(DT, pedal, 0.0, 0.0, *cmd)
                        k += 1
                    client.send_rig(**{f: getattr(meas, f) for f in (
                        "wheel_angle", "wheel_rate", "pedal_motor_torque_applied", "bar_angle",
                        "bar_rate", "bar_motor_torque_applied", "lean_angle", "brake")})
                    client.drain()
                    if client.outputs:
                        last = client.outputs[-1]
                        if last["flags"] & OUT_FLAG_RIG_ACTIVE:
                            cmd = (last["pedal_motor_torque"], last["handlebar_motor_torque"])
                        rows.append((k * DT, rig.wheel_rate * r_wheel, last["speed"], cmd[0]))
        finally:
            gc.enable()
            gc.unfreeze()
        final = run.stop()
    rows = np.array(rows)
    t, v_rig, v_bike, motor = rows.T
    settled = t > 0.5
    # every rig packet sent reached the engine and was used (loopback: no loss)
    assert final["packets_in"]["accepted"] >= 0.99 * client.seq - 1
    assert final["watchdog"]["trips"] == 0  # the rig stream was never lost
    # the surge accelerated the virtual bicycle ...
    assert v_bike[t > 1.95].max() > v_bike[(t > 0.9) & (t < 1.0)].mean() + 0.1
    # ... and the roller followed it: the motor emulates the bicycle's inertia and drag
    err = np.abs(v_rig[settled] - v_bike[settled])
    # Offline, in lock-step, the same loop has a p99 error of 0.06 m/s (the estimators'
    # filter delay: the error passes 0.05 m/s for about 3 % of the time, at the surge's two
    # edges). In real time a preempted engine or test process adds brief excursions; measured
    # on the loaded 2-core project machine with SCHED_FIFO: median 1-3 mm/s, p90 1-5 cm/s;
    # without it: median up to 1.7 cm/s. Without the motor's emulation the roller would run
    # away from the bicycle at about 2 m/s per second.
    assert np.median(err) < 0.02, np.median(err)  # m/s
    assert np.percentile(err, 90) < 0.1, np.percentile(err, 90)
    # after the surge, the two have come back together (a median: robust to one late sample)
    assert np.median(err[t[settled] > 2.5]) < 0.05
    assert np.any(motor != 0.0)

"""The server-side bridge and the engine-side drive, against the emulator over loopback TCP."""

import asyncio
import math
import time

import pytest

from velosim.stability.longitudinal import LongitudinalParams
from velosim.trainer import open_link
from velosim.trainer.bridge import TrainerBridge
from velosim.trainer.drive import TrainerDrive
from velosim.trainer.emulator import TrainerEmulator
from velosim.trainer.resistance import SimulationSchedule, quantised, simulation_parameters


def test_simulation_parameters_from_velosims_resistances():
    lon = LongitudinalParams(crr=0.004, crr_front=0.006, cda=0.45, air_density=1.2)
    values, clipped = simulation_parameters(math.atan(0.05), lon, headwind=2.0,
                                            rear_load_fraction=0.6)
    assert values == pytest.approx({"wind_speed": 2.0, "grade": 5.0,
                                    "crr": 0.6 * 0.004 + 0.4 * 0.006, "cw": 1.2 * 0.45})
    assert not clipped
    values, clipped = simulation_parameters(0.0, LongitudinalParams(crr=0.05, cda=3.0))
    assert values["crr"] == pytest.approx(0.0255) and values["cw"] == pytest.approx(2.55)
    assert sorted(clipped) == ["crr", "cw"]


def test_schedule_rate_and_resolution():
    sch = SimulationSchedule(2.0)
    v = {"wind_speed": 0.0, "grade": 3.0, "crr": 0.004, "cw": 0.6}
    assert sch.due(v, 0.0)
    sch.sent(v, 0.0)
    assert not sch.due({**v, "grade": 4.0}, 0.3)        # faster than 2 Hz
    assert not sch.due({**v, "grade": 3.009}, 1.0)      # within one 0.01 % step
    assert not sch.due({**v, "grade": 3.01}, 1.0)       # exactly one step: not more than it
    assert sch.due({**v, "grade": 3.02}, 1.0)
    assert quantised({"grade": 3.004, "wind_speed": 0.0004, "crr": 0.00404, "cw": 0.614}) == \
        pytest.approx({"grade": 3.0, "wind_speed": 0.0, "crr": 0.004, "cw": 0.61})


def test_drive_agrees_with_the_reference_functions():
    import numpy as np

    from velosim.estimators.power import (
        crank_torque_for_wheel_power,
        crank_torque_from_cadence,
    )

    rng = np.random.default_rng(5)
    for method in ("wheel", "crank"):
        d = TrainerDrive(0.34, 2.56, watchdog_s=1.0, method=method)
        for _ in range(2000):
            power, cadence = rng.uniform(-100, 1500), rng.uniform(0, 130)
            speed = rng.uniform(-2, 20)
            d.update({"power": power, "cadence": cadence}, 0)
            want = crank_torque_for_wheel_power(power, speed, 0.34, 2.56) if method == "wheel" \
                else crank_torque_from_cadence(power, cadence)
            assert d.crank_torque(speed, 0) == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_drive_watchdog_and_methods():
    d = TrainerDrive(wheel_radius=0.3, crank_per_wheel=2.5, watchdog_s=1.0)
    assert d.crank_torque(5.0, 0) == 0.0
    d.update({"power": 200.0, "cadence": 90.0, "fresh": True}, now_ns=0)
    assert d.crank_torque(5.0, 500_000_000) == pytest.approx(2.5 * 200 * 0.3 / 5.0)
    assert d.crank_torque(5.0, 1_000_000_001) == 0.0            # stale: zero drive
    d.update({"power": "nonsense"}, now_ns=0)
    assert d.rejected == 1
    c = TrainerDrive(0.3, 2.5, method="crank")
    c.update({"power": 200.0, "cadence": 90.0}, 0)
    assert c.crank_torque(5.0, 0) == pytest.approx(200 / (3 * math.pi))


def test_grade_under_the_rear_wheel_reaches_the_trainer_at_its_resolution():
    grades = [0.0, 0.02, 0.0512, -0.031, 0.0731]   # rad, as the engine's telemetry says

    async def body():
        emu = TrainerEmulator(port=0, notify_hz=20.0, power=210.0)
        await emu.start()
        link = open_link(f"dircon://127.0.0.1:{emu.port}", watchdog_s=0.5)
        samples = []
        lon = LongitudinalParams()
        bridge = TrainerBridge(link, lon, samples.append, rate_hz=4.0)
        link.start()
        assert await link.wait_connected(5.0)
        for alpha in grades:
            t_end = time.monotonic() + 0.5
            while time.monotonic() < t_end:
                bridge.on_telemetry({"grade": alpha})
                await asyncio.sleep(1 / 60)
        await bridge.close()
        await emu.stop()
        return emu, samples, bridge

    emu, samples, bridge = asyncio.run(asyncio.wait_for(body(), 30))
    got = [s["grade"] for s in emu.simulations_received]
    want = [100 * math.tan(a) for a in grades]
    assert len(got) == len(grades)       # one set per change, none repeated
    for g, w in zip(got, want, strict=True):
        assert abs(g - w) <= 0.005 + 1e-9  # within the 0.01 % resolution (rounding)
    assert all(s["crr"] == pytest.approx(0.005) and s["cw"] == pytest.approx(0.61)
               for s in emu.simulations_received)
    assert samples and all(s["power"] == 210.0 for s in samples if s["fresh"])
    assert bridge.status()["simulation_sets_sent"] == len(grades)


def test_nothing_is_sent_before_control_is_granted():
    """Telemetry from the first step on: the road is sent only after Request Control (FTMS),
    so the first Set Indoor Bike Simulation Parameters is answered at once."""
    async def body():
        emu = TrainerEmulator(port=0, notify_hz=20.0, power=180.0)
        await emu.start()
        link = open_link(f"dircon://127.0.0.1:{emu.port}", watchdog_s=0.5)
        bridge = TrainerBridge(link, LongitudinalParams(), lambda s: None, rate_hz=4.0)
        link.start()
        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:
            bridge.on_telemetry({"grade": 0.04})
            await asyncio.sleep(0.001)
        await bridge.close()
        await emu.stop()
        return emu, link

    emu, link = asyncio.run(asyncio.wait_for(body(), 30))
    ops = [t.split(": ", 1)[1].split(" ")[0] for _, t in emu.received if ": " in t
           and t.split(": ", 1)[1].split(" ")[0].isupper()]
    assert "SET_INDOOR_BIKE_SIMULATION_PARAMETERS" in ops
    assert ops.index("REQUEST_CONTROL") < ops.index("SET_INDOOR_BIKE_SIMULATION_PARAMETERS")
    assert link.problems["control_no_indication"] == 0
    assert len(emu.simulations_received) == 1


def test_erg_mode_sends_target_power_once_per_connection():
    async def body():
        emu = TrainerEmulator(port=0, notify_hz=20.0, power=150.0)
        await emu.start()
        link = open_link(f"dircon://127.0.0.1:{emu.port}", watchdog_s=0.5)
        bridge = TrainerBridge(link, LongitudinalParams(), lambda s: None, erg_power=260.0)
        link.start()
        assert await link.wait_connected(5.0)
        for _ in range(30):
            bridge.on_telemetry({"grade": 0.03})
            await asyncio.sleep(0.02)
        await asyncio.sleep(0.3)
        power = link.sample()["power"]
        await bridge.close()
        await emu.stop()
        return emu, power

    emu, power = asyncio.run(asyncio.wait_for(body(), 30))
    assert power == 260.0 and not emu.simulations_received
    assert sum("SET_TARGET_POWER" in t for _, t in emu.received) == 1

"""FIT activities: written with fit-tool, read back with fitdecode (an independent reader)."""

from collections import Counter
from datetime import UTC, datetime

import fitdecode
import numpy as np
import pytest

from velosim.errors import DataFileError, ParameterError
from velosim.store.fit_activity import build_fit_activity, write_fit_activity

START = datetime(2024, 5, 1, 8, 0, 0, tzinfo=UTC)


def ride(n=900, georeferenced=True):
    t = np.arange(n, dtype=float)
    speed = 7.0 + 0.5 * np.sin(t / 60)
    distance = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]))])
    rec = {"time": t, "distance": distance, "speed": speed,
           "power": 200 + 30 * np.sin(t / 45), "cadence": np.full(n, 88.0),
           "heart_rate": 130 + 10 * np.sin(t / 300), "altitude": 400 + 0.03 * distance}
    if georeferenced:
        rec["lat"] = 46.0 + distance / 111_000
        rec["lon"] = np.full(n, 7.0)
    return rec


def read_back(path):
    frames = Counter()
    records, laps, sessions = [], [], []
    with fitdecode.FitReader(str(path), check_crc=fitdecode.CrcCheck.RAISE) as fit:
        for fr in fit:
            if isinstance(fr, fitdecode.FitDataMessage):
                frames[fr.name] += 1
                row = {f.name: f.value for f in fr.fields}
                {"record": records, "lap": laps, "session": sessions}.get(fr.name, []).append(row)
    return frames, records, laps, sessions


def test_activity_read_back_with_fitdecode(tmp_path):
    rec = ride()
    path = write_fit_activity(tmp_path / "ride.fit", rec, start=START, lap_distance=1000.0)
    frames, records, laps, sessions = read_back(path)
    assert frames["file_id"] == 1 and frames["activity"] == 1 and frames["session"] == 1
    assert len(records) == 900
    assert records[0]["timestamp"] == START
    r = records[500]
    assert r["distance"] == pytest.approx(rec["distance"][500], abs=0.01)   # 1 cm in FIT
    assert r["power"] == round(rec["power"][500])
    assert r["speed"] == pytest.approx(rec["speed"][500], abs=1e-3)
    assert r["heart_rate"] == round(rec["heart_rate"][500]) and r["cadence"] == 88
    assert r["altitude"] == pytest.approx(rec["altitude"][500], abs=0.2)    # 0.2 m in FIT
    # positions in semicircles: degrees = semicircles * 180 / 2**31
    assert r["position_lat"] * 180 / 2**31 == pytest.approx(rec["lat"][500], abs=1e-6)
    assert r["position_long"] * 180 / 2**31 == pytest.approx(7.0, abs=1e-6)
    s = sessions[0]
    assert s["sport"] == "cycling" and s["num_laps"] == len(laps)
    assert s["total_distance"] == pytest.approx(rec["distance"][-1], abs=0.01)
    assert s["total_elapsed_time"] == pytest.approx(899.0)
    assert s["avg_power"] == round(rec["power"].mean())
    assert len(laps) == int(rec["distance"][-1] // 1000) + 1
    assert sum(lap["total_distance"] for lap in laps) == pytest.approx(rec["distance"][-1],
                                                                       abs=0.05)


def test_writing_a_fit_file_leaves_logging_as_it_was(tmp_path):
    # fit-tool's import calls logging.basicConfig(): velosim's records were printed twice
    import subprocess
    import sys

    code = ("import logging, numpy as np\n"
            "from velosim.store.fit_activity import write_fit_activity\n"
            "write_fit_activity(r'%s', {'time': np.arange(3.0), 'distance': np.arange(3.0)})\n"
            "print(len(logging.getLogger().handlers))\n" % (tmp_path / "a.fit"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "0", out


def test_the_built_file_passes_fit_tools_profile_validation():
    from fit_tool import validate_fit_file

    report = validate_fit_file(build_fit_activity(ride(120), start=START))
    assert not report.findings


def test_without_a_georeferenced_route_there_are_no_positions(tmp_path):
    path = write_fit_activity(tmp_path / "ride.fit", ride(60, georeferenced=False), start=START)
    _, records, _, _ = read_back(path)
    assert len(records) == 60 and "position_lat" not in records[10]


def test_bad_records_are_one_line_errors_and_nothing_is_written(tmp_path):
    rec = ride(30)
    rec["time"][10] = rec["time"][9]
    with pytest.raises(ParameterError, match="strictly increasing"):
        write_fit_activity(tmp_path / "a.fit", rec)
    with pytest.raises(ParameterError, match="power"):
        write_fit_activity(tmp_path / "a.fit", {**ride(30), "power": np.ones(29)})
    with pytest.raises(ParameterError, match="watts"):
        write_fit_activity(tmp_path / "a.fit", {**ride(30), "watts": np.ones(30)})
    assert not list(tmp_path.iterdir())
    (tmp_path / "a-file").write_text("x")
    with pytest.raises(DataFileError, match="cannot write"):
        write_fit_activity(tmp_path / "a-file" / "a.fit", ride(30))

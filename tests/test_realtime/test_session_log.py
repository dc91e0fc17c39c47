"""Session log: flushed as it goes, read back exactly, damaged files reported by line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from velosim.errors import DataFileError
from velosim.realtime.session_log import SessionLog, meta_path, read_log


def test_rows_are_on_disk_before_close_and_read_back(tmp_path):
    path = tmp_path / "s.csv"
    log = SessionLog(path, ["time", "speed", "rig_brake"], {"time": "s", "speed": "m/s"},
                     {"rate_hz": 1000.0})
    block = np.array([[0.001, 5.0, math.nan], [0.002, 5.000123456789, 0.5]])
    log.write_block(block)
    # a crash now would keep these rows: they are in the file already
    columns, data, meta = read_log(path)
    assert columns == ["time", "speed", "rig_brake"]
    # each unit with the digits it is resolved to: 1 us of time, 10 um/s of speed
    assert np.array_equal(data[:, :2], [[0.001, 5.0], [0.002, 5.00012]])
    assert math.isnan(data[0, 2]) and data[1, 2] == 0.5
    assert meta["units"]["speed"] == "m/s" and meta["rate_hz"] == 1000.0
    log.close({"steps": 2})
    assert json.loads(meta_path(path).read_text())["summary"] == {"steps": 2}


def test_a_cut_last_line_is_tolerated(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("time,speed\n0.1,5\n0.2,5.1\n0.3")
    _columns, data, _ = read_log(path)
    assert data.shape == (2, 2)


@pytest.mark.parametrize("text, line", [("", 1), ("a,b\n1,2\n", 1), ("time,x\n1,2,3\n2,3\n", 2),
                                        ("time,x\n1,zz\n", 2)])
def test_bad_logs(tmp_path, text, line):
    path = tmp_path / "b.csv"
    path.write_text(text)
    with pytest.raises(DataFileError) as e:
        read_log(path)
    assert e.value.line == line


def test_missing_log(tmp_path):
    with pytest.raises(DataFileError, match="cannot read"):
        read_log(tmp_path / "none.csv")


def test_log_path_is_checked_without_leaving_a_file(tmp_path):
    from velosim.realtime.session_log import check_log_path

    fresh = tmp_path / "s.csv"
    assert check_log_path(fresh) == fresh
    assert not fresh.exists()  # the check leaves no empty log
    with pytest.raises(DataFileError, match="new does not exist"):
        check_log_path(tmp_path / "new" / "s.csv")
    assert not (tmp_path / "new").exists()  # and makes no directory for a typo
    kept = tmp_path / "old.csv"
    kept.write_text("time\n1\n")
    check_log_path(kept)
    assert kept.read_text() == "time\n1\n"  # nor touches an existing one
    (tmp_path / "f").write_text("")
    with pytest.raises(DataFileError, match="directory"):
        check_log_path(tmp_path / "f" / "s.csv")


def write_demo_log(path, n=50):
    t = np.arange(1, n + 1) * 0.005
    log = SessionLog(path, ["time", "speed", "surface_id", "rig_brake", "flags"], {},
                     {"rate_hz": 1000.0, "surfaces": {"0": "asphalt"}})
    log.write_block(np.column_stack([t, 5 + 0 * t, 0 * t, np.full(n, math.nan),
                                     np.full(n, 1.0)]))
    log.close({"steps": n})


@pytest.mark.parametrize("edit, field, needle", [
    # issue 9: each was a traceback from `velosim replay`
    (lambda b: b.replace(b",5,", b",\xff\xfe,", 1), None, "not UTF-8"),
    (lambda b: b.replace(b",1\r\n", b",1e300\r\n", 1), "flags", "flags = '1e300'"),
    (lambda b: b.replace(b",1\r\n", b",-5\r\n", 1), "flags", "flags = '-5'"),
    (lambda b: b.replace(b"0.01,", b"inf,", 1), "time", "time = 'inf'"),
    (lambda b: b.replace(b"0.01,", b"nan,", 1), "time", "time = 'nan'"),
    (lambda b: b.replace(b",5,", b",1_000,", 1), "speed", "speed = '1_000'"),
    (lambda b: b.replace(b"0.01,", b",", 1), "time", "time is empty"),
    (lambda b: b + b'0.9,"5\x00",0,,1\r\n0.95,5,0,,1\r\n', "speed", "speed = '5\\x00'"),
    (lambda b: b + b'0.9,"' + b"5" * 200_000 + b'",0,,1\r\n0.95,5,0,,1\r\n', None, "CSV"),
])
def test_damaged_logs_are_one_line_errors(tmp_path, edit, field, needle):
    from velosim.realtime.replay import load_replay

    path = tmp_path / "s.csv"
    write_demo_log(path)
    path.write_bytes(edit(path.read_bytes()))
    with pytest.raises(DataFileError) as e:
        load_replay(path)
    text = str(e.value)
    assert needle in text and str(path) in text and "\n" not in text
    assert e.value.line is not None and e.value.line >= 2


@pytest.mark.parametrize("sidecar, needle", [
    ({"surfaces": ["asphalt"]}, "surfaces = ['asphalt']: expected an object"),
    ({"surfaces": {"x": "asphalt"}}, "surfaces = {'x': 'asphalt'}"),
    ({"rate_hz": "1000"}, "rate_hz = '1000'"),
    ({"rate_hz": 1e300}, "rate_hz = 1e+300"),
    ({"units": ["m"]}, "units = ['m']"),
    ([1, 2], "expected a JSON object"),
])
def test_damaged_sidecars_are_one_line_errors(tmp_path, sidecar, needle):
    path = tmp_path / "s.csv"
    write_demo_log(path)
    meta_path(path).write_text(json.dumps(sidecar))
    with pytest.raises(DataFileError) as e:
        read_log(path)
    assert needle in str(e.value) and str(meta_path(path)) in str(e.value)
    meta_path(path).write_bytes(b"{\xff")
    with pytest.raises(DataFileError, match="not a readable JSON sidecar"):
        read_log(path)


def _fuzz_log(tmp_path, body: bytes, sidecar: bytes | None) -> None:
    from velosim.realtime.replay import load_replay, telemetry_rows

    path = tmp_path / "f.csv"
    path.write_bytes(body)
    if sidecar is None:
        meta_path(path).unlink(missing_ok=True)
    else:
        meta_path(path).write_bytes(sidecar)
    try:
        columns, data, meta = load_replay(path)
    except DataFileError as exc:
        assert "\n" not in str(exc)
        return
    assert np.all(np.isfinite(data[:, columns.index("time")]))
    for tel in telemetry_rows(columns, data, meta):
        assert isinstance(tel["surface"], str) and isinstance(tel["flags"], (int, float))


def _fuzzed_logs():
    from hypothesis import strategies as st

    cell = st.one_of(st.sampled_from(["", "1", "-5", "0.005", "1e300", "inf", "nan", "-0",
                                      "4294967296", "1_0", "x", "\u0663"]),
                     st.floats().map(repr), st.integers().map(str), st.text(max_size=6))
    header = st.lists(st.sampled_from(["time", "speed", "flags", "surface_id", "rig_brake",
                                       "", "time "]), min_size=1, max_size=6)
    rows = st.lists(st.lists(cell, min_size=1, max_size=6), max_size=8)
    csv_text = st.tuples(header, rows).map(
        lambda hr: ("\n".join(",".join(r) for r in [hr[0], *hr[1]]) + "\n").encode())
    side = st.one_of(st.none(), st.binary(max_size=40), st.sampled_from([
        b'{"surfaces": []}', b'{"surfaces": {"0": "a"}}', b'{"rate_hz": -1}', b"[]",
        b'{"surfaces": {"99999999999": "a"}}', b"[" * 3000]))
    return st.tuples(st.one_of(csv_text, st.binary(max_size=200)), side)


def test_fuzzed_logs_and_sidecars_load_or_fail_in_one_line(tmp_path):
    from fuzz_support import DEFAULT_EXAMPLES, fuzz_settings
    from hypothesis import given

    @fuzz_settings(2 * DEFAULT_EXAMPLES)
    @given(_fuzzed_logs())
    def examples_(case):
        _fuzz_log(tmp_path, *case)

    examples_()


@pytest.mark.slow
def test_fuzzed_logs_and_sidecars_big_budget(tmp_path):
    from fuzz_support import SLOW_EXAMPLES, fuzz_settings
    from hypothesis import given

    @fuzz_settings(SLOW_EXAMPLES)
    @given(_fuzzed_logs())
    def examples_(case):
        _fuzz_log(tmp_path, *case)

    examples_()


def test_values_are_written_with_their_units_digits(tmp_path):
    from velosim.realtime.session_log import DECIMALS, fixed

    assert fixed(9.994999999999999, 6) == "9.995"  # a step grid's time, as the grid has it
    assert fixed(-0.0000001, 6) == "0" and fixed(math.nan, 6) == "" and fixed(3.0, 6) == "3"
    assert fixed(-1.23456789, DECIMALS["rad"]) == "-1.234568"
    assert fixed(1e300, 4) == "1e+300"  # (no model value is this large; exact if one is)
    path = tmp_path / "d.csv"
    cols = ["time", "roll", "seat_acc_z", "steer_torque", "rear_tyre_force", "flags"]
    units = {"time": "s", "roll": "rad", "seat_acc_z": "m/s^2", "steer_torque": "N m",
             "rear_tyre_force": "N", "flags": "1"}
    log = SessionLog(path, cols, units, {})
    log.write_block(np.array([[1 / 3, 0.123456789, 1.23456789, 0.98765432, 612.3456789, 33]]))
    log.close()
    assert path.read_text().splitlines()[1] == "0.333333,0.123457,1.2346,0.988,612.35,33"

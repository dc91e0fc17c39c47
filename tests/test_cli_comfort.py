"""``velosim comfort weights`` and ``velosim comfort evaluate``: JSON contract, physics, errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from velosim.cli import run
from velosim.cli.comfort import WEIGHTING_NAMES
from velosim.comfort.metrics import evaluate
from velosim.comfort.weighting import WEIGHTINGS, weighting_factor


def run_json(argv, capsys):
    assert run(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_weighting_names_match_the_library():
    assert set(WEIGHTING_NAMES) == set(WEIGHTINGS)


def test_weights_json_contract_and_values(capsys):
    out = run_json(["comfort", "weights", "--weighting", "Wk", "--freqs", "1,2,4", "--json"],
                   capsys)
    assert set(out) == {"weighting", "freqs_hz", "factors"}
    assert out["weighting"] == "Wk"
    assert out["freqs_hz"] == [1.0, 2.0, 4.0]
    assert out["factors"][0] == pytest.approx(0.482, abs=5e-4)  # ISO 2631-1 check value
    assert np.allclose(out["factors"], weighting_factor("Wk", [1.0, 2.0, 4.0]))


def test_weights_default_frequencies_and_table(capsys):
    out = run_json(["comfort", "weights", "--weighting", "Wd", "--json"], capsys)
    assert out["freqs_hz"][0] == 0.5 and out["freqs_hz"][-1] == 80.0
    assert len(out["freqs_hz"]) == 23
    assert run(["comfort", "weights", "--weighting", "We", "--freqs", "15.915494"]) == 0
    assert "0.06287" in capsys.readouterr().out  # ISO 8041-1 We at 100 rad/s


@pytest.fixture
def ride_csv(tmp_path):
    fs = 1000.0
    t = np.arange(round(20 * fs)) / fs
    rng = np.random.default_rng(11)
    az = 9.81 + 0.8 * np.sin(2 * np.pi * 6.0 * t) + 0.2 * rng.standard_normal(t.size)
    path = tmp_path / "ride.csv"
    lines = ["# seat post accelerometer", "time,ax,az"]
    lines += [f"{ti:.3f},0.0,{ai:.9f}" for ti, ai in zip(t, az, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path, np.round(az, 9), fs


def test_evaluate_json_contract_equals_library(ride_csv, capsys):
    path, az, fs = ride_csv
    out = run_json(["comfort", "evaluate", str(path), "--column", "az", "--rate", "1000",
                    "--weighting", "Wk", "--json"], capsys)
    assert {"a_w", "vdv", "mtvv", "crest_factor", "reaction"} <= set(out)
    # the JSON says what it measured, in what units
    assert out["weighting"] == "Wk" and out["rate_hz"] == 1000.0 and out["samples"] == az.size
    assert out["units"]["a_w"] == "m/s^2" and out["units"]["vdv"] == "m/s^1.75"
    assert out["duration_s"] == pytest.approx(20.0) and out["settle_s"] == 0.0
    ref = evaluate(az, fs, "Wk")
    for key in ("a_w", "vdv", "mtvv", "crest_factor"):
        assert out[key] == pytest.approx(getattr(ref, key), rel=1e-12)
    assert out["reaction"] == ref.reaction
    # gravity is blocked; the 6 Hz sine gives 0.8/sqrt(2) |Wk(6)|, the white noise of r.m.s.
    # 0.2 gives 0.2 [mean of |Wk|^2 over 0..fs/2]^(1/2); the two add in mean square
    f = np.linspace(0.0, fs / 2.0, 20001)
    noise = 0.2 * np.sqrt(np.mean(weighting_factor("Wk", f) ** 2))
    sine = 0.8 / np.sqrt(2.0) * weighting_factor("Wk", 6.0)
    assert out["a_w"] == pytest.approx(np.hypot(sine, noise), rel=0.02)


def test_evaluate_settle_leaves_out_the_start(ride_csv, capsys):
    path, az, fs = ride_csv
    out = run_json(["comfort", "evaluate", str(path), "--column", "az", "--rate", "1000",
                    "--settle", "2.5", "--json"], capsys)
    ref = evaluate(az, fs, "Wk", settle=2.5)
    assert out["mtvv"] == pytest.approx(ref.mtvv, rel=1e-12)
    assert out["a_w"] != pytest.approx(evaluate(az, fs, "Wk").a_w, rel=1e-9)
    assert run(["comfort", "evaluate", str(path), "--column", "az", "--rate", "1000",
                "--settle", "-1"]) == 2
    assert "--settle = '-1': expected a settling time in [0, 86400] s" in capsys.readouterr().err


def test_evaluate_text_output(ride_csv, capsys):
    path, _, _ = ride_csv
    assert run(["comfort", "evaluate", str(path), "--column", "az", "--rate", "1000"]) == 0
    out = capsys.readouterr().out
    assert "a_w" in out and "VDV" in out and "6.3.3" in out


@pytest.mark.parametrize(("content", "args", "needle"), [
    ("t,az\n0,1\n0.001,abc\n", ["--column", "az", "--rate", "1000"], "bad.csv:3:"),
    ("t,az\n0,1\n0.001,2\n", ["--column", "ay", "--rate", "1000"], "no column 'ay'"),
    ("t,az\n0,1\n0.001,2\n", ["--column", "az", "--rate", "-5"], "rate"),
    ("t,az\n0,1\n0.001,2\n", ["--column", "az", "--rate", "1000"], "duration"),  # < 1 s
    ("t,az\n0,1\n0.001,2\n", ["--column", "az", "--rate", "1000", "--weighting", "W9"],
     "--weighting"),
    # below twice the 100 Hz band limit: the error alone, no low-rate warning before it
    ("x,az\n0,1\n0.001,2\n", ["--column", "az", "--rate", "150"], "at least 200 Hz for Wk"),
    # the rate: given, or from the time column; not both disagreeing, not neither
    ("t,az\n0,1\n0.001,2\n", ["--column", "az", "--rate", "150"], "time column 't', 1000 Hz"),
    ("x,az\n0,1\n0.001,2\n", ["--column", "az"], "--rate = None: expected a sample rate"),
    ("t,az\n0,1\n0.001,2\n0.003,1\n", ["--column", "az"], "not evenly sampled"),
    ("t,az\n0,1\n0.001,2\n", ["--column", "az", "--time-column", "s"], "no time column 's'"),
])
def test_evaluate_errors_exit_2_in_one_line(tmp_path, content, args, needle, capsys):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    assert run(["comfort", "evaluate", str(path), *args]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("velosim: error:")
    assert needle in lines[0]
    assert captured.out == ""


def test_bad_csv_in_a_real_process_gives_no_traceback(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,az\n0,1\n0.001,nan\n")
    proc = subprocess.run([sys.executable, "-m", "velosim", "comfort", "evaluate", str(path),
                           "--column", "az", "--rate", "1000"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"velosim: error: {path}:3: column 'az': 'nan' is not a "
                                   "plain decimal number")


def test_missing_file_and_bad_freqs_are_usage_errors(tmp_path, capsys):
    assert run(["comfort", "evaluate", str(tmp_path / "none.csv"), "--column", "az",
                "--rate", "1000"]) == 2
    assert run(["comfort", "weights", "--freqs", "-1,2"]) == 2
    assert "freqs" in capsys.readouterr().err


def test_not_utf8_is_a_data_file_error(tmp_path, capsys):
    path = tmp_path / "bin.csv"
    path.write_bytes(b"\xff\xfe\x00t,az\n")
    assert run(["comfort", "evaluate", str(path), "--column", "az", "--rate", "1000"]) == 2
    assert "not a UTF-8 text file" in capsys.readouterr().err


@pytest.mark.parametrize("cmd", ["weights", "evaluate"])
def test_help(cmd, capsys):
    assert run(["comfort", cmd, "--help"]) == 0
    assert "Usage:" in capsys.readouterr().out


def _sine_record(fs=1000.0, seconds=12.0):
    t = np.arange(round(seconds * fs)) / fs
    # 4 Hz, 1/sqrt(2) m/s^2 r.m.s., switched on at t = 0
    return t.tolist(), np.sin(2 * np.pi * 4.0 * t).tolist()


@pytest.mark.parametrize("write", [
    # the rate from the time column, however the spreadsheet wrote it
    lambda t, a: '"time, s","a_z"\n' + "".join(f"{x:.3f},{y!r}\n"
                                              for x, y in zip(t, a, strict=True)),
    lambda t, a: "time;a_z\n" + "".join(f"{x:.3f};{y:.12f}\n".replace(".", ",")
                                        for x, y in zip(t, a, strict=True)),
    lambda t, a: "time_ms\ta_z\n" + "".join(f"{1000 * x:.1f}\t{y!r}\n"
                                            for x, y in zip(t, a, strict=True)),
])
def test_the_rate_comes_from_the_time_column(tmp_path, capsys, write):
    t, a = _sine_record()
    path = tmp_path / "sine.csv"
    path.write_text(write(t, a))
    out = run_json(["comfort", "evaluate", str(path), "--column", "a_z", "--json"], capsys)
    assert out["rate_hz"] == 1000.0 and out["rate_from"].startswith("time column")
    assert out["a_w"] == pytest.approx(evaluate(a, 1000.0, "Wk").a_w, rel=1e-9)


def test_settle_gives_the_stationary_crest_factor_of_a_sine(tmp_path, capsys):
    # A sine switched on at t = 0 makes the weighting filter ring: its crest factor reads
    # about 1.5 instead of sqrt(2). --settle (2.6 s for Wk, the filter's settling time) leaves
    # the start-up out; the text output says so when it is not used.
    t, a = _sine_record()
    path = tmp_path / "sine.csv"
    path.write_text("time,a_z\n" + "".join(f"{x:.3f},{y!r}\n" for x, y in zip(t, a, strict=True)))
    raw = run_json(["comfort", "evaluate", str(path), "--column", "a_z", "--json"], capsys)
    settled = run_json(["comfort", "evaluate", str(path), "--column", "a_z", "--settle", "2.6",
                        "--json"], capsys)
    assert raw["crest_factor"] > 1.45
    assert settled["crest_factor"] == pytest.approx(np.sqrt(2.0), rel=2e-3)
    assert raw["weighting_settling_time_s"] == pytest.approx(2.6, abs=0.05)
    assert run(["comfort", "evaluate", str(path), "--column", "a_z"]) == 0
    assert "--settle 2.6 leaves it out" in capsys.readouterr().out

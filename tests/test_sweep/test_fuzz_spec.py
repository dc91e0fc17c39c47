"""Hostile sweep specs (and the files they name): every one ends in a finished sweep or exit 2
with one line, never a traceback, a hang or a half-written --out (issue 13, the project's fuzz
pattern of tests/fuzzing.py)."""

import contextlib
import io
import os
import tempfile
from pathlib import Path

import pytest

from fuzzing import TOML_VALUES, fuzz_tests, mutated, write
from velosim.cli import run as cli
from velosim.errors import VelosimError
from velosim.params import load_bicycle
from velosim.sweep.kinds import prepare
from velosim.sweep.spec import load_spec

STABILITY = """kind = "stability"
bicycle = "benchmark"
[vary]
c   = { start = 0.04, stop = 0.12, num = 3 }
lam = { values = [0.25, 0.3, 0.35] }
[sample]
n = 4
seed = 1
normal = { mB = { mean = 85.0, std = 5.0 } }
[stability]
v_max = 12.0
speeds = { start = 0.0, stop = 10.0, num = 3 }
"""
FROM_FILE = """kind = "stability"
bicycle = "MeasuredBenchmark.txt"
[sample]
n = 5
seed = 2
from = "MeasuredBenchmark.txt"
uniform = { c = { low = 0.05, high = 0.1 } }
"""
COMFORT = """kind = "comfort"
bicycle = "benchmark"
[comfort]
road = "asphalt"
duration = 1.0
speed = 4.0
vibration = "he2005"
[vary]
speed = { values = [3.0, 6.0] }
"""
RIDE = """kind = "ride"
[ride]
scenario = "scenario.toml"
[vary]
"rider.target_speed" = { values = [4.0, 5.0] }
duration = { values = [1.0] }
"""
SCENARIO = """name = "short"
duration = 1.0
[[route]]
road = "asphalt"
length = 40.0
[rider]
target_speed = 4.5
"""


def _measured() -> str:
    bike = load_bicycle("benchmark").to_dict()
    return "".join(f"{k} = {v!r}+/-{abs(v) * 0.01!r}\n" if k != "g" else f"{k} = {v!r}\n"
                   for k, v in bike.items())


MEASURED = _measured()


def run_cli(args: list[str]) -> tuple[int, str]:
    """``velosim ARGS`` in this process: (exit code, stderr)."""
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = cli(args)
    return code, err.getvalue()


def assert_finished_or_one_line(code: int, err: str, out_dir: Path) -> None:
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert all(line.startswith(("velosim: warning:", "velosim: note:")) for line in lines[:-1]
               ), err
    if code == 0:
        assert (out_dir / "_sweep.json").exists()
        return
    assert code == 2, (code, err)
    assert lines and lines[-1].startswith("velosim: error: "), err
    if not (out_dir / "_sweep.json").exists():
        assert not out_dir.exists()            # refused before anything was written


def _cheap(spec) -> bool:
    """A spec whose run costs little enough for the fuzz (others are checked up to prepare)."""
    if spec.n_designs > 300 or any(len(a.values) > 300 for a in spec.axes):
        return False
    if spec.kind == "stability":
        return True
    if spec.kind == "comfort":
        durations = [spec.options.get("duration", 10.0)] + [
            v for a in spec.axes if a.name == "duration" for v in a.values]
        return spec.n_designs <= 4 and "duration" not in {d.name for d in spec.distributions} \
            and all(isinstance(d, int | float) and d <= 2.0 for d in durations)
    return False


def _check_spec(content) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = tmp / "spec.toml"
        write(path, content)
        (tmp / "MeasuredBenchmark.txt").write_text(MEASURED)
        (tmp / "scenario.toml").write_text(SCENARIO)
        out = tmp / "out"
        try:
            spec = load_spec(path)
        except VelosimError as exc:
            assert "\n" not in str(exc) and str(exc).startswith(str(path)), str(exc)
            spec = None
        if spec is None or _cheap(spec):
            code, err = run_cli(["sweep", str(path), "--out", str(out), "--workers", "0",
                                 "--json"])
            assert_finished_or_one_line(code, err, out)
            return
        try:
            prepare(spec)
        except VelosimError as exc:
            assert "\n" not in str(exc), str(exc)


test_spec_fuzz, test_spec_fuzz_slow = fuzz_tests(
    mutated([STABILITY, FROM_FILE, COMFORT, RIDE], values=TOML_VALUES), _check_spec)


# -- the defects the fuzz is there for, by name ------------------------------------------------
def _sweep(tmp_path, spec_path) -> tuple[int, str, Path]:
    out = tmp_path / "out"
    code, err = run_cli(["sweep", str(spec_path), "--out", str(out), "--workers", "0"])
    return code, err, out


def test_a_deeply_nested_spec_is_one_line(tmp_path):
    spec = tmp_path / "deep.toml"
    spec.write_text('kind = "stability"\nx = ' + "[" * 600 + "]" * 600 + "\n")
    code, err, out = _sweep(tmp_path, spec)
    assert code == 2 and err.count("\n") == 1 and "nested deeper" in err, err
    assert str(spec) in err and not out.exists()


def test_a_device_or_a_directory_as_the_spec_is_one_line(tmp_path):
    for name, reason in (("/dev/zero", "not a regular file"), (str(tmp_path), "directory")):
        code, err, out = _sweep(tmp_path, name)
        assert code == 2 and err.count("\n") == 1 and reason in err, err
        assert not out.exists()


@pytest.mark.parametrize("body", [
    '[ride]\nscenario = "/dev/zero"\n',
    '[ride]\nscenario = "deep.toml"\n',
    '[ride]\nscenario = "binary.toml"\n',
])
def test_a_hostile_scenario_named_by_a_ride_spec_is_one_line(tmp_path, body):
    (tmp_path / "deep.toml").write_text("duration = " + "[" * 600 + "]" * 600 + "\n")
    (tmp_path / "binary.toml").write_bytes(b"duration = 1.0\n\xff\xfe\x00\n")
    spec = tmp_path / "spec.toml"
    spec.write_text('kind = "ride"\n[vary]\nduration = { values = [1.0] }\n' + body)
    code, err, out = _sweep(tmp_path, spec)
    assert code == 2 and err.count("\n") == 1, err
    assert not out.exists()


@pytest.mark.parametrize("name", ["/dev/zero", "fifo.txt", "Deep.txt"])
def test_a_hostile_from_file_is_one_line(tmp_path, name):
    os.mkfifo(tmp_path / "fifo.txt")
    (tmp_path / "Deep.txt").write_bytes(b"w = 1.02\n" + b"\x00" * 64)
    spec = tmp_path / "spec.toml"
    spec.write_text(f'kind = "stability"\n[sample]\nn = 3\nfrom = "{name}"\n')
    code, err, out = _sweep(tmp_path, spec)
    assert code == 2 and err.count("\n") == 1, err
    assert not out.exists()


def test_a_spec_too_large_is_refused_before_reading(tmp_path):
    spec = tmp_path / "big.toml"
    with spec.open("wb") as f:
        f.write(b'kind = "stability"\n')
        f.truncate(64 * 1024**2)
    code, err, out = _sweep(tmp_path, spec)
    assert code == 2 and err.count("\n") == 1 and "bytes, more than" in err, err
    assert not out.exists()

"""The command line under random numeric options (issue 9: hostile input is normal input).

Hypothesis drives ``velosim.cli.run`` in this process with huge, tiny, negative, NaN, infinite,
empty and non-numeric values for the numeric options of the cheap commands. Each run either
succeeds (exit 0) with finite numbers in its JSON, or fails with exit 2 and exactly one line on
stderr, no traceback and nothing on stdout. A fixed, derandomised budget by default
(``tests/fuzzing.py``); ``pytest -m slow`` runs the big one.
"""

from __future__ import annotations

import io
import json
import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzing import _COMMON, SLOW_EXAMPLES
from velosim.cli import run

#: Examples per command in the default run (about 10 ms each).
FAST_EXAMPLES = 40

#: Values nobody meant to type, and some they did.
NASTY = ["", " ", "nan", "NaN", "inf", "-inf", "infinity", "1e308", "-1e308", "1e309", "1e-308",
         "5e-324", "-5e-324", "0", "-0", "0.0", "1_000", "1e3", "0x10", "\u0661\u0662",
         "\uff11", "9" * 400, "-" + "9" * 30, "1,5", "1.5.2", "--", "-", "+", ".", "e5", "true",
         "\x00", "\u202e1", "1 2", "+5", " 5 ", "1e-5", "-0.5", "3.5", "40", "40.0000001", "100",
         "1e5", "12345678"]


def numbers(lo: float = -1e3, hi: float = 1e3) -> st.SearchStrategy[str]:
    """A value as text: nasty tokens, any float, plausible ones in [lo, hi], integers, text."""
    return st.one_of(
        st.sampled_from(NASTY),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.floats(lo, hi).map(lambda x: f"{x:g}"),
        st.integers(-10**12, 10**12).map(str),
        st.text(max_size=6),
    )


def _run(argv: list[str]) -> tuple[int, str, str]:
    """``run(argv)`` with stdout and stderr captured (text and bytes, as click writes them)."""
    out, err = io.TextIOWrapper(io.BytesIO(), encoding="utf-8"), io.StringIO()
    saved = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = out, err
    try:
        code = run(argv)
    finally:
        sys.stdout, sys.stderr = saved
    out.flush()
    return code, out.buffer.getvalue().decode("utf-8"), err.getvalue()


def _finite(obj, allow_null: bool) -> bool:
    if isinstance(obj, dict):
        return all(_finite(v, allow_null) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v, allow_null) for v in obj)
    if obj is None:
        return allow_null
    if isinstance(obj, float):
        return math.isfinite(obj)
    return True


def check(argv: list[str], allow_null: bool = False) -> None:
    """Exit 0 with finite JSON, or exit 2 with one stderr line and no traceback."""
    code, out, err = _run(argv)
    assert "Traceback" not in err and "Warning:" not in err, (argv, err)
    if code == 0:
        doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in {argv}"))
        assert _finite(doc, allow_null), (argv, out[:300])
        return
    assert code == 2, (argv, code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("velosim: error: "), (argv, err)
    assert out == "", (argv, out[:300])


# ----------------------------------------------------------------------------- commands
def options(draw, spec: list[tuple[str, st.SearchStrategy[str]]]) -> list[str]:
    """``--flag=value`` for each (flag, plausible values): each value plausible, or (about one
    option in each command line) hostile, so that both the checks and the work behind them
    are reached."""
    out = []
    for flag, plausible in spec:
        hostile = draw(st.integers(0, len(spec))) == 0
        out.append(f"{flag}={draw(numbers() if hostile else plausible)}")
    return out


def floats(lo: float, hi: float) -> st.SearchStrategy[str]:
    return st.floats(lo, hi).map(repr)


def ints(lo: int, hi: int) -> st.SearchStrategy[str]:
    return st.integers(lo, hi).map(str)


def eig_argv(draw) -> list[str]:
    start, stop, count = options(draw, [("a", floats(-40, 40)), ("b", floats(-40, 40)),
                                        ("c", ints(1, 300))])
    speeds = ":".join(x.split("=", 1)[1] for x in (start, stop, count))
    return ["eig", f"--speeds={speeds}", *options(draw, [("--grade", floats(-60, 60))]),
            "--json"]


def critical_argv(draw) -> list[str]:
    return ["critical-speeds", *options(draw, [("--max-speed", floats(0.1, 40)),
                                               ("--grade", floats(-30, 30))]), "--json"]


def weights_argv(draw) -> list[str]:
    n = draw(st.integers(1, 5))
    freqs = ",".join(x.split("=", 1)[1] for x in options(draw, [("f", floats(0.001, 1e4))] * n))
    return ["comfort", "weights", f"--weighting={draw(st.sampled_from(['Wk', 'Wd', 'Wf', 'Wh']))}",
            f"--freqs={freqs}", "--json"]


def modes_argv(draw) -> list[str]:
    return ["vibration", "modes", *options(draw, [("--wheelbase", floats(0.5, 20))]), "--json"]


def frf_argv(draw) -> list[str]:
    return ["vibration", "frf", *options(draw, [("--speed", floats(0.01, 40)),
                                                ("--fmin", floats(0.001, 10)),
                                                ("--fmax", floats(10, 2000)),
                                                ("--points", ints(2, 2000))]), "--json"]


COMMANDS = {"eig": (eig_argv, False), "critical-speeds": (critical_argv, True),
            "comfort-weights": (weights_argv, False), "vibration-modes": (modes_argv, False),
            "vibration-frf": (frf_argv, False)}


@st.composite
def command_lines(draw, name: str) -> list[str]:
    return COMMANDS[name][0](draw)


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    """A 3 s vertical acceleration record without a time column (--rate needed)."""
    path = tmp_path_factory.mktemp("fuzz") / "az.csv"
    t = np.arange(3000) / 1000.0
    path.write_text("az\n" + "\n".join(f"{v:.6f}" for v in np.sin(2 * np.pi * 5 * t)) + "\n")
    return path


@pytest.fixture(scope="module")
def road_db(tmp_path_factory):
    """A road database with the built-in roads (created once for the module)."""
    path = tmp_path_factory.mktemp("fuzzdb") / "roads.sqlite"
    assert _run(["roads", "list", "--db", str(path), "--json"])[0] == 0
    return path


@pytest.mark.parametrize("name", sorted(COMMANDS))
@settings(max_examples=FAST_EXAMPLES, derandomize=True, **_COMMON)
@given(data=st.data())
def test_numeric_options_succeed_finite_or_fail_in_one_line(name, data):
    check(data.draw(command_lines(name)), allow_null=COMMANDS[name][1])


@settings(max_examples=FAST_EXAMPLES, derandomize=True, **_COMMON)
@given(data=st.data())
def test_comfort_evaluate_rate_and_settle(record, data):
    check(evaluate_argv(data.draw, record))


def evaluate_argv(draw, record) -> list[str]:
    return ["comfort", "evaluate", str(record), "--column", "az",
            *options(draw, [("--rate", floats(200, 1e5)), ("--settle", floats(0, 2))]),
            "--json"]


@settings(max_examples=FAST_EXAMPLES, derandomize=True, **_COMMON)
@given(data=st.data())
def test_roads_lengths(road_db, data):
    db = ["--db", str(road_db)]
    check(["roads", "iri", "asphalt", *db, *options(data.draw, [("--section", floats(0.5, 2e3))]),
           "--json"])
    check(["roads", "show", "asphalt", *db, *options(data.draw, [("--base", floats(0.01, 1e6))]),
           "--json"])


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(COMMANDS))
@settings(max_examples=SLOW_EXAMPLES, **_COMMON)
@given(data=st.data())
def test_numeric_options_big_budget(name, data):
    check(data.draw(command_lines(name)), allow_null=COMMANDS[name][1])


@pytest.mark.slow
@settings(max_examples=SLOW_EXAMPLES, **_COMMON)
@given(data=st.data())
def test_comfort_evaluate_big_budget(record, data):
    check(evaluate_argv(data.draw, record))

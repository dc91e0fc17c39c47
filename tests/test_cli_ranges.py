"""Every numeric option of the core commands has a documented range (issue 9): the bounds are
the library's, shown in --help, and a value outside (or not a plain finite decimal) is one
line naming the option, the value and the range, exit 2, before anything runs."""

import pytest

from velosim.cli import _ranges, run


def test_the_cli_bounds_are_the_librarys():
    from velosim.cli.roads import MAX_ERD_CHANNEL
    from velosim.model import limits
    from velosim.params.validation import PLAUSIBLE
    from velosim.road import profile
    from velosim.scenario.recorded import MAX_RECORD_TIME
    from velosim.scenario.ride import MAX_OUTPUT_SAMPLES
    from velosim.store.formats import _ERD_MAX_CHANNELS
    from velosim.vibration.ride import SAMPLE_RATE

    assert _ranges.MAX_SPEED == limits.MAX_SPEED
    assert _ranges.MAX_WHEELBASE == PLAUSIBLE["w"][1]
    assert (_ranges.MIN_SPACING, _ranges.MAX_SPACING, _ranges.MAX_ROAD_LENGTH) == (
        profile.MIN_SPACING, profile.MAX_SPACING, profile.MAX_LENGTH)
    assert _ranges.MAX_COMFORT_DURATION == MAX_OUTPUT_SAMPLES / SAMPLE_RATE
    assert _ranges.MAX_RECORD_TIME == MAX_RECORD_TIME
    assert MAX_ERD_CHANNEL == _ERD_MAX_CHANNELS


#: (argv with {v} for the value, option named in the error, values refused)
REFUSED = [
    (["vibration", "frf", "--speed", "{v}"], "--speed",
     ["1e308", "41", "0", "-5", "nan", "inf", "1_0", "", "x", "\u0665"]),
    (["vibration", "frf", "--speed", "5", "--fmin", "{v}"], "--fmin",
     ["0", "1e-4", "2000", "-1", "nan"]),
    (["vibration", "frf", "--speed", "5", "--fmax", "{v}"], "--fmax",
     ["0.001", "2001", "inf", "0.4"]),
    (["vibration", "frf", "--speed", "5", "--points", "{v}"], "--points",
     ["1", "100001", "1e3", "1_000", "4.0", "-3"]),
    (["vibration", "modes", "--wheelbase", "{v}"], "--wheelbase", ["0", "21", "1e308", "nan"]),
    (["comfort", "weights", "--freqs", "{v}"], "--freqs",
     ["1e308", "0", "1,nan", "1,,2", "", "1e-4", "20000", ",".join(["1"] * 100_001)]),
    (["comfort", "ride", "--road", "asphalt", "--speed", "{v}"], "--speed", ["1e308", "0"]),
    (["comfort", "ride", "--road", "asphalt", "--speed", "4", "--duration", "{v}"],
     "--duration", ["0.5", "1001", "1e308"]),
    (["comfort", "compare", "--speed", "4", "--base", "{v}"], "--base", ["0", "1e7", "-1"]),
    (["critical-speeds", "--max-speed", "{v}"], "--max-speed", ["0.05", "41", "nan", "200"]),
    (["critical-speeds", "--grade", "{v}"], "--grade", ["90", "-90", "nan", "1e308"]),
    (["eig", "--grade", "{v}"], "--grade", ["90", "inf"]),
    (["eig", "--speeds", "{v}"], "--speeds",
     ["0:1e308:3", "-41:0:3", "0:10:0", "0:10:1000001", "nan:1:2", "0:10:1e3", "0:10",
      "::", "0:10:1_0"]),
    (["roads", "show", "asphalt", "--base", "{v}"], "--base", ["0", "1e7", "nan"]),
    (["roads", "iri", "asphalt", "--section", "{v}"], "--section", ["0", "-1", "1e308"]),
    (["roads", "hf", "asphalt", "--out", "{tmp}/hf.csv", "--base", "{v}"], "--base",
     ["0", "inf"]),
    (["roads", "synth", "--iso-class", "A", "--length", "{v}"], "--length",
     ["0", "1e7", "nan"]),
    (["roads", "synth", "--iso-class", "A", "--length", "10", "--spacing", "{v}"],
     "--spacing", ["1e-7", "101", "0"]),
    (["roads", "synth", "--iso-class", "A", "--length", "10", "--seed", "{v}"], "--seed",
     ["-1", "1.5", "1e3", "9" * 31]),
    (["roads", "import", "{tmp}/x.erd", "--name", "x", "--format", "erd", "--channel", "{v}"],
     "--channel", ["0", "10001", "1.0"]),
    (["roads", "import", "{tmp}/x.gpx", "--name", "x", "--format", "gpx", "--smoothing",
      "{v}"], "--smoothing", ["-1", "10001", "nan"]),
]


@pytest.mark.parametrize(("argv", "option", "value"),
                         [(a, o, v) for a, o, values in REFUSED for v in values],
                         ids=lambda x: repr(x)[:40] if isinstance(x, str) else None)
def test_a_value_outside_the_range_is_one_line_naming_the_option(argv, option, value,
                                                                 tmp_path, monkeypatch,
                                                                 capsys):
    db = tmp_path / "roads.sqlite"
    monkeypatch.setenv("VELOSIM_DB", str(db))
    argv = [a.format(v=value, tmp=tmp_path) for a in argv]
    assert run(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1, captured.err
    assert err[0].startswith(f"velosim: error: {option} = "), err[0]
    assert "expected" in err[0] and "Traceback" not in captured.err
    assert captured.out == "" and not db.exists()   # refused before anything ran


def test_the_edges_of_the_ranges_are_accepted(capsys):
    assert run(["vibration", "frf", "--speed", "40", "--fmin", "0.001", "--fmax", "2000",
                "--points", "2", "--json"]) == 0
    assert run(["comfort", "weights", "--freqs", "0.001,10000", "--json"]) == 0
    assert run(["eig", "--speeds", "-40:40:3", "--json"]) == 0
    assert run(["critical-speeds", "--max-speed", "40", "--grade", "-89.9", "--json"]) == 0
    capsys.readouterr()


def test_issue_9_cases(capsys):
    """`comfort weights --freqs 1e308` printed |W| nan with exit 0; `vibration frf --speed
    1e308` was accepted."""
    assert run(["comfort", "weights", "--freqs", "1e308"]) == 2
    assert run(["vibration", "frf", "--speed", "1e308"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["velosim: error: --freqs = '1e308': expected 1 to 100,000 comma-separated "
                   "numbers, each in [0.001, 10000] Hz (for example 1,2,4)",
                   "velosim: error: --speed = '1e308': expected a speed in (0, 40] m/s"]


@pytest.mark.parametrize(("argv", "shown"), [
    (["vibration", "frf"], "0.0<x<=40.0"),
    (["comfort", "ride"], "1.0<=x<=1000.0"),
    (["comfort", "evaluate"], "0.0<=x<=86400.0"),
    (["roads", "synth"], "1e-06<=x<=100.0"),
    (["critical-speeds"], "0.1<=x<=40.0"),
    (["eig"], "[-40, 40]"),
    (["comfort", "weights"], "[0.001, 10000]"),
])
def test_help_shows_the_ranges(argv, shown, capsys):
    assert run([*argv, "--help"]) == 0
    assert shown in " ".join(capsys.readouterr().out.split())

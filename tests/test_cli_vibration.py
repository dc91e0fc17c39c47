"""CLI: velosim vibration modes/frf, velosim comfort ride/compare (JSON contracts, errors)."""

import json

import numpy as np
import pytest

from velosim.cli import run
from velosim.vibration import VibrationParams, frequency_response, modes


def _json(capsys, argv):
    assert run(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_modes_json_contract(capsys):
    data = _json(capsys, ["vibration", "modes", "--json"])
    assert set(data) == {"frequencies_hz", "damping_ratios", "modes"}
    m = modes(VibrationParams())
    np.testing.assert_allclose(data["frequencies_hz"], m.frequencies_hz)
    np.testing.assert_allclose(data["damping_ratios"], m.damping_ratios)
    assert len(data["modes"]) == 4 and set(data["modes"][0]) == {"Zc", "Zb", "beta", "theta"}


def test_modes_follow_the_wheelbase(capsys):
    short = _json(capsys, ["vibration", "modes", "--json", "--wheelbase", "0.95"])
    long_ = _json(capsys, ["vibration", "modes", "--json", "--wheelbase", "1.25"])
    # a longer wheelbase stiffens the frame's pitch on the tyres (k l^2 grows)
    assert max(long_["frequencies_hz"]) > max(short["frequencies_hz"])


def test_frf_json_and_plot(capsys, tmp_path):
    plot = tmp_path / "frf.png"
    data = _json(capsys, ["vibration", "frf", "--speed", "5", "--output", "frame_heave",
                          "--points", "51", "--fmin", "0.001", "--fmax", "25", "--json",
                          "--plot", str(plot)])
    assert plot.stat().st_size > 1000
    fr = frequency_response(VibrationParams(), data["freqs_hz"], 5.0, outputs="frame_heave")
    np.testing.assert_allclose(data["magnitude"], fr.magnitude("frame_heave"), rtol=1e-9)
    assert data["magnitude"][0] == pytest.approx(1.0, rel=1e-4)  # the road's heave, quasi-static
    # log-spaced, as the field plots transmissibility
    np.testing.assert_allclose(data["freqs_hz"], np.geomspace(0.001, 25, 51), rtol=1e-12)


def test_frf_table_and_json_show_every_peak(capsys):
    """The seat's response at 5 m/s peaks at 14.58 Hz (between the 13.6 and 16.7 Hz modes, with
    the wheelbase delay); the table must show it, not step over it."""
    from velosim.vibration import VibrationParams, frequency_response

    data = _json(capsys, ["vibration", "frf", "--speed", "5", "--json"])
    f = np.geomspace(0.5, 50, 20001)
    mag = frequency_response(VibrationParams(), f, 5.0, outputs="seat_z").magnitude("seat_z")
    top = float(f[np.argmax(mag)])
    assert top == pytest.approx(14.58, abs=0.01)
    peaks = data["peaks"]
    best = max(peaks, key=lambda p: p["magnitude"])
    assert best["freq_hz"] == pytest.approx(top, rel=2e-4)
    assert best["magnitude"] == pytest.approx(float(mag.max()), rel=1e-6)
    assert run(["vibration", "frf", "--speed", "5"]) == 0
    table = capsys.readouterr().out
    assert f"{best['freq_hz']:9.3f}" in table and "peak" in table


@pytest.mark.parametrize("argv", [
    ["vibration", "frf", "--speed", "0"],
    ["vibration", "frf", "--speed", "5", "--fmin", "0"],
    ["vibration", "frf", "--speed", "5", "--fmin", "10", "--fmax", "5"],
    ["vibration", "frf", "--speed", "5", "--output", "nose"],
    ["vibration", "modes", "--params", "/no/such/file.toml"],
    ["vibration", "modes", "--wheelbase", "0.2"],
])
def test_user_errors_are_one_line_exit_2(capsys, argv):
    assert run(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("velosim: error:")


def test_comfort_ride_json_contract_and_plot(capsys, tmp_path):
    db = tmp_path / "roads.sqlite"
    plot = tmp_path / "fig11.png"
    data = _json(capsys, ["comfort", "ride", "--road", "asphalt", "--speed", "4",
                          "--duration", "5", "--db", str(db), "--json", "--plot", str(plot)])
    assert set(data) == {"road", "speed", "a_w", "vdv", "crest_factor", "mtvv", "reaction",
                         "weightings"}
    assert data["weightings"] == {"seat_z": "Wk", "frame_z": "Wk", "handlebar_z": "Wh"}
    for key in ("a_w", "vdv", "crest_factor", "mtvv"):
        assert set(data[key]) == {"seat_z", "frame_z", "handlebar_z"}
        assert all(v > 0 for v in data[key].values())
    assert data["road"] == "asphalt" and data["speed"] == 4.0
    assert isinstance(data["reaction"], str) and plot.stat().st_size > 1000


def test_comfort_compare_orders_the_roads(capsys, tmp_path):
    db = tmp_path / "roads.sqlite"
    plot = tmp_path / "fig12.png"
    assert run(["comfort", "compare", "--roads", "asphalt,cobblestone", "--speed", "4",
                "--duration", "4", "--db", str(db), "--json", "--plot", str(plot)]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert set(data) == {"speed", "roads"}
    by_road = {r["road"]: r for r in data["roads"]}
    assert by_road["cobblestone"]["a_w"]["seat_z"] > 3 * by_road["asphalt"]["a_w"]["seat_z"]
    assert plot.stat().st_size > 1000
    # lift-off on cobblestone is reported on stderr, never hidden
    assert "lift off" in captured.err


@pytest.mark.parametrize("extra", [["--road", "nowhere", "--speed", "4"],
                                   ["--road", "asphalt", "--speed", "4", "--duration", "1000"],
                                   ["--road", "asphalt", "--speed", "-3"]])
def test_comfort_ride_errors_are_one_line(capsys, tmp_path, extra):
    assert run(["comfort", "ride", "--db", str(tmp_path / "r.sqlite"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("velosim: error:")


@pytest.mark.parametrize(("plot", "needle"), [("fig.xyz", "ending in"), ("fig", "ending in"),
                                              ("afile/fig.png", "is not a directory"),
                                              ("nodir/fig.png", "nodir does not exist")])
@pytest.mark.parametrize("cmd", [["vibration", "frf", "--speed", "5"],
                                 ["comfort", "ride", "--road", "asphalt", "--speed", "4"]])
def test_unwritable_plot_is_a_one_line_error_before_any_work(capsys, tmp_path, monkeypatch,
                                                              cmd, plot, needle):
    (tmp_path / "afile").write_text("")
    monkeypatch.chdir(tmp_path)
    assert run([*cmd, "--db", str(tmp_path / "r.sqlite"), "--plot", plot]
               if cmd[0] == "comfort" else [*cmd, "--plot", plot]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("velosim: error: --plot") and needle in err[0]
    assert captured.out == "" and not (tmp_path / "r.sqlite").exists()   # nothing was done


def test_plot_into_a_missing_directory_is_refused_and_nothing_is_created(capsys, tmp_path):
    plot = tmp_path / "new" / "dir" / "frf.svg"
    assert run(["vibration", "frf", "--speed", "5", "--points", "11", "--plot", str(plot)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{tmp_path / 'new' / 'dir'} does not exist" in err[0]
    assert list(tmp_path.iterdir()) == []   # no directory made for a typo


def test_plot_is_written_atomically(capsys, tmp_path):
    plot = tmp_path / "frf.svg"
    assert run(["vibration", "frf", "--speed", "5", "--points", "11", "--plot", str(plot)]) == 0
    assert plot.read_text().lstrip().startswith("<?xml")
    assert [p.name for p in tmp_path.iterdir()] == ["frf.svg"]   # no temporary file left


def test_compare_checks_every_road_before_riding(capsys, tmp_path, monkeypatch):
    import velosim.vibration.ride as ride_module

    def no_ride(*args, **kwargs):
        raise AssertionError("rode before every road was found")

    monkeypatch.setattr(ride_module, "ride_comfort", no_ride)
    assert run(["comfort", "compare", "--roads", "asphalt,nowhere", "--speed", "4",
                "--db", str(tmp_path / "r.sqlite")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nowhere" in err[0]


def test_cli_name_lists_are_the_library_ones():
    # the CLI lists them itself so that --help does not import NumPy/Numba
    from velosim.cli.comfort_ride import POINTS
    from velosim.cli.vibration import OUTPUTS
    from velosim.vibration.model import OUTPUT_NAMES
    from velosim.vibration.ride import COMFORT_POINTS

    assert OUTPUTS == OUTPUT_NAMES
    assert POINTS == COMFORT_POINTS

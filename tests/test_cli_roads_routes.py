"""`velosim roads import FILE --format gpx|fit|tcx`, `roads show`, `list`, `delete` for routes."""

import json

import pytest

from test_store.route_support import straight_climb, write_fit, write_gpx, write_tcx
from velosim.cli import run

WRITERS = {"gpx": write_gpx, "fit": write_fit, "tcx": write_tcx}


@pytest.mark.parametrize("fmt", ["gpx", "fit", "tcx"])
def test_import_show_list_delete(tmp_path, capsys, fmt):
    db = str(tmp_path / "roads.sqlite")
    pts, length = straight_climb(2000.0, grade=0.05)
    path = WRITERS[fmt](tmp_path / f"climb.{fmt}", pts)
    assert run(["roads", "import", str(path), "--format", fmt, "--name", "climb",
                "--db", db]) == 0
    assert "imported route climb" in capsys.readouterr().out
    assert run(["roads", "show", "climb", "--json", "--db", db]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["length_m"] == pytest.approx(length, rel=2e-3)
    assert info["total_ascent_m"] == pytest.approx(100.0, abs=0.5)
    assert info["max_grade_percent"] == pytest.approx(5.0, abs=0.1)
    assert run(["roads", "show", "climb", "--db", db]) == 0
    out = capsys.readouterr().out
    assert "total ascent" in out and "maximum grade    5.0" in out
    # a pure climb has no descent: not its smallest climbing grade called one
    assert "(steepest descent none)" in out, out
    assert run(["roads", "list", "--db", db]) == 0
    assert "climb" in capsys.readouterr().out
    assert run(["roads", "delete", "climb", "--db", db]) == 0
    assert "deleted route climb" in capsys.readouterr().out


def test_show_names_the_steepest_descent_of_a_route_that_goes_down(tmp_path, capsys):
    db = str(tmp_path / "roads.sqlite")
    pts, _ = straight_climb(1000.0, grade=-0.03)
    path = write_gpx(tmp_path / "down.gpx", pts)
    assert run(["roads", "import", str(path), "--format", "gpx", "--name", "down",
                "--db", db]) == 0
    capsys.readouterr()
    assert run(["roads", "show", "down", "--db", db]) == 0
    assert "(steepest descent -3.00 %)" in capsys.readouterr().out


@pytest.mark.parametrize("argv, expected", [
    (["--name", "asphalt"], "a name not used by a road"),
    (["--surface", "gravel-nowhere"], "--surface"),
    (["--smoothing", "-5"], "--smoothing = '-5'"),
])
def test_route_import_errors_are_one_line(tmp_path, capsys, argv, expected):
    db = str(tmp_path / "roads.sqlite")
    pts, _ = straight_climb(500.0)
    path = write_gpx(tmp_path / "c.gpx", pts)
    args = ["roads", "import", str(path), "--format", "gpx", "--db", db, *argv]
    if "--name" not in argv:
        args += ["--name", "c"]
    assert run(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err and expected in err


def test_a_bad_route_file_changes_nothing(tmp_path, capsys):
    db = str(tmp_path / "roads.sqlite")
    pts, _ = straight_climb(500.0)
    path = write_gpx(tmp_path / "c.gpx", pts, with_ele=False)
    assert run(["roads", "import", str(path), "--format", "gpx", "--name", "c",
                "--db", db]) == 2
    assert "no elevation" in capsys.readouterr().err
    assert run(["roads", "list", "--json", "--db", db]) == 0
    assert not [r for r in json.loads(capsys.readouterr().out) if r.get("route")]

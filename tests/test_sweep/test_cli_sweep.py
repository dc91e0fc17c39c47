"""``velosim sweep``: exit codes and one-line errors, the summary, --json, --plot, resume and a
changed spec through the command line, the missing extra named."""

import ast
import contextlib
import json
import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from velosim.cli import run as cli
from velosim.sweep.dataset import part_files

GRID = """
kind = "stability"
bicycle = "benchmark"
[vary]
c = { start = 0.0, stop = 0.12, num = 7 }
lam = { start = 0.15, stop = 0.45, num = 4 }
"""


def test_summary_json_and_resume(tmp_path, write_spec, capsys):
    spec = write_spec(GRID)
    out = tmp_path / "out"
    assert cli(["sweep", str(spec), "--out", str(out), "--workers", "0", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert (first["designs"], first["computed"], first["resumed"]) == (28, 28, 0)
    assert first["self_stable"] > 0 and first["refused"] == 0
    assert cli(["sweep", str(spec), "--out", str(out), "--workers", "0", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert (again["computed"], again["resumed"]) == (0, 28)
    assert cli(["sweep", str(spec), "--out", str(out), "--workers", "0"]) == 0
    table = capsys.readouterr().out
    assert "self-stable" in table and "28 of 28" in table


def test_changed_spec_is_refused_in_one_line(tmp_path, write_spec, capsys):
    out = tmp_path / "out"
    assert cli(["sweep", str(write_spec(GRID)), "--out", str(out), "--workers", "0"]) == 0
    capsys.readouterr()
    changed = write_spec(GRID.replace("num = 7", "num = 8"), "changed.toml")
    assert cli(["sweep", str(changed), "--out", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another sweep" in err and "vary.c.num" in err


@pytest.mark.parametrize(("args", "text"), [
    (["--workers", "-1"], "--workers"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
])
def test_bad_options(tmp_path, write_spec, capsys, args, text):
    code = cli(["sweep", str(write_spec(GRID)), "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert code == 2 and text in err and err.count("\n") == 1


def _velosim(args, timeout=90):
    """``python -m velosim ARGS`` as its own process (a client left behind shows at its exit)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[2] / "src") + os.pathsep + \
        env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "velosim", *args], env=env, timeout=timeout,
                          capture_output=True, text=True)


@pytest.fixture
def silent_server():
    """The address of a TCP server that accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held, stop = [], threading.Event()

    def accept():
        server.settimeout(0.2)
        while not stop.is_set():
            with contextlib.suppress(OSError):
                held.append(server.accept()[0])

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(5)
        for conn in held:
            conn.close()
        server.close()


def _closed_port() -> int:
    with socket.socket() as s:            # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(("address", "text"), [
    ("garbage", "--scheduler = 'garbage': expected a Dask scheduler address"),
    ("tcp://127.0.0.1:99999", "expected a Dask scheduler address"),
    ("closed", "cannot connect (Connection refused)"),
    ("silent", "cannot connect to a Dask scheduler there within"),
])
def test_a_scheduler_that_cannot_be_reached_is_one_line_and_writes_nothing(
        tmp_path, write_spec, silent_server, address, text):
    address = {"closed": f"tcp://127.0.0.1:{_closed_port()}", "silent": silent_server
               }.get(address, address)
    out = tmp_path / "X"
    done = _velosim(["sweep", str(write_spec(GRID)), "--out", str(out), "--scheduler",
                     address])
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and text in done.stderr, done.stderr
    assert address.split("//")[-1] in done.stderr        # the address is named
    assert "Exception ignored" not in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()                              # nothing created, nothing half-written


def test_a_scheduler_that_cannot_be_reached_keeps_an_existing_out(tmp_path, write_spec,
                                                                  capsys):
    out = tmp_path / "out"
    spec = write_spec(GRID)
    assert cli(["sweep", str(spec), "--out", str(out), "--workers", "0", "--json"]) == 0
    part_files(out)[-1].unlink()                          # a chunk to redo
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    code = cli(["sweep", str(spec), "--out", str(out), "--scheduler",
                f"tcp://127.0.0.1:{_closed_port()}"])
    assert code == 2 and capsys.readouterr().err.count("\n") == 1
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


def test_bad_spec_file(tmp_path, write_spec, capsys):
    assert cli(["sweep", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read" in capsys.readouterr().err
    bad = write_spec('kind = "stability"\n[vary]\nc = { start = 0.1, stop = inf, num = 3 }\n')
    assert cli(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "vary.c.stop = inf" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()          # refused before anything was written


def test_plot_of_the_stable_region(tmp_path, write_spec, capsys):
    out = tmp_path / "out"
    assert cli(["sweep", str(write_spec(GRID)), "--out", str(out), "--workers", "0",
                "--plot", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    png = Path(summary["plot"])
    assert png == out / "stable_region.png" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    one = write_spec('kind = "stability"\n[vary]\nc = { start = 0.0, stop = 0.2, num = 30 }\n',
                     "one.toml")
    assert cli(["sweep", str(one), "--out", str(tmp_path / "one"), "--workers", "0",
                "--plot"]) == 0
    assert (tmp_path / "one" / "stable_region.png").exists()
    capsys.readouterr()
    three = write_spec(GRID + "w = { values = [1.0, 1.1] }\n", "three.toml")
    assert cli(["sweep", str(three), "--out", str(tmp_path / "three"), "--plot"]) == 2
    assert "one or two varied parameters" in capsys.readouterr().err
    assert not (tmp_path / "three").exists()


@pytest.mark.parametrize("module", ["dask", "distributed", "pyarrow", "pandas"])
def test_the_missing_extra_is_named(tmp_path, write_spec, capsys, monkeypatch, module):
    monkeypatch.setitem(sys.modules, module, None)     # import fails as when not installed
    out = tmp_path / "o"
    code = cli(["sweep", str(write_spec(GRID)), "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err
    assert code == 2 and "pip install 'velosim[sweep]'" in err and module in err
    assert err.count("\n") == 1 and not out.exists()


def test_a_broken_extra_is_named_too(tmp_path, write_spec):
    """pyarrow found but failing to import (a broken install): one line, not a traceback."""
    fake = tmp_path / "site" / "pyarrow"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('raise ImportError("libarrow.so: cannot open shared '
                                      'object file")\n')
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path / "site"), str(
        Path(__file__).resolve().parents[2] / "src"), env.get("PYTHONPATH", "")])
    out = tmp_path / "o"
    done = subprocess.run([sys.executable, "-m", "velosim", "sweep", str(write_spec(GRID)),
                           "--out", str(out), "--workers", "0"], env=env, timeout=120,
                          capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "pyarrow" in done.stderr, done.stderr
    assert "velosim[sweep]" in done.stderr and not out.exists()


def test_sweep_is_listed(capsys):
    assert cli(["--help"]) == 0
    assert "sweep" in capsys.readouterr().out


def test_dask_is_imported_only_by_the_sweep_adapter():
    """The architecture: the sweep is an adapter over the core's kernels, Dask at that edge
    only (velosim.sweep.execute), nothing below it importing the sweep."""
    package = Path(__file__).resolve().parents[2] / "src" / "velosim"
    offenders = []
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package).as_posix()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                top = name.split(".")[0]
                if top in ("dask", "distributed") and rel != "sweep/execute.py":
                    offenders.append(f"{rel} imports {name}")
                if name.startswith("velosim.sweep") and not rel.startswith(("sweep/", "cli/")):
                    offenders.append(f"{rel} imports {name}")
    assert not offenders, offenders

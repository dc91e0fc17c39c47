"""Stability sweeps: every design equals the single-design path (`critical_speeds`, LAPACK
eigenvalues) to 1e-10, on grids and samples, serially and on a real 2-worker Dask cluster;
refusals; the Parquet dataset, its metadata, resume and a changed spec."""

import json
import math
import warnings

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from velosim import __version__
from velosim.errors import ParameterError, VelosimWarning
from velosim.params import BENCHMARK_FIELDS, Bicycle, load_bicycle
from velosim.stability import companion_eigenvalues, critical_speeds
from velosim.sweep import read_results, run, summarize, sweep
from velosim.sweep.dataset import MANIFEST, part_files

GRID = {"kind": "stability", "bicycle": "benchmark",
        "vary": {"c": {"start": 0.0, "stop": 0.14, "num": 6},
                 "lam": {"values": [0.2, 0.3141592653589793, 0.5]}}}
SAMPLE = {"kind": "stability", "bicycle": "benchmark",
          "sample": {"n": 40, "seed": 3, "normal": {"mB": {"mean": 50.0, "std": 40.0},
                                                   "xB": {"mean": 0.3, "std": 0.2}},
                     "uniform": {"c": {"low": -0.2, "high": 0.2}}}}


def _assert_equals_single_design_path(df):
    base = load_bicycle("benchmark").to_dict()
    names = [c for c in df.columns if c in BENCHMARK_FIELDS]
    for row in df.itertuples(index=False):
        if row.refused is not None:
            continue
        bike = Bicycle(**{**base, **{n: getattr(row, n) for n in names}})
        ref = critical_speeds(bike)
        low, high = ref.stable if ref.stable is not None else (math.nan, math.nan)
        for got, want in ((row.weave, ref.weave), (row.capsize, ref.capsize),
                          (row.stable_min, low), (row.stable_max, high)):
            want = math.nan if want is None else want
            assert (math.isnan(got) and math.isnan(want)) or got == want \
                or abs(got - want) <= 1e-10, (row, ref)


def test_grid_serially_equals_the_single_design_path(tmp_path):
    df = run(GRID, tmp_path / "out", workers=0)
    assert list(df["design"]) == list(range(18))
    assert set(df.columns) >= {"c", "lam", "weave", "capsize", "stable_min", "stable_max",
                               "refused"}
    # row-major over the axes, the last fastest
    assert list(df["lam"][:3]) == [0.2, 0.3141592653589793, 0.5]
    assert df["c"][3] == pytest.approx(0.028, abs=1e-15)
    _assert_equals_single_design_path(df)


def test_sample_with_refusals_equals_the_single_design_path(tmp_path):
    df = run(SAMPLE, tmp_path / "out", workers=0)
    assert len(df) == 40
    refused = df[df["refused"].notna()]
    assert 0 < len(refused) < 40   # negative masses and the like: refused, not computed
    for row in refused.itertuples():
        assert math.isnan(row.weave)
        with pytest.raises(ParameterError) as exc:
            Bicycle(**{**load_bicycle("benchmark").to_dict(), "mB": row.mB, "xB": row.xB,
                       "c": row.c})
        e = exc.value
        assert row.refused == f"{e.field} = {e.value!r}: expected {e.expected}"
    _assert_equals_single_design_path(df)


#: 200 designs about the rear frame's triangle inequality (IBxx + IBzz = 12 kg m^2): about
#: 40 % warned (IByy past it, which no equation uses), some refused (negative masses).
WARNED = {"kind": "stability", "sample": {"n": 200, "seed": 4, "normal": {
    "IByy": {"mean": 11.9, "std": 0.5}, "mB": {"mean": 30.0, "std": 20.0}}}}


def _per_design_warnings(row) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            Bicycle(**{**load_bicycle("benchmark").to_dict(), "IByy": row.IByy, "mB": row.mB})
        except ParameterError:
            return []
    return [str(w.message) for w in caught if issubclass(w.category, VelosimWarning)]


def test_warnings_are_a_column_the_same_in_every_mode(tmp_path, client, capsys):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        serial = run(WARNED, tmp_path / "serial", workers=0)
    assert not [w for w in caught if issubclass(w.category, VelosimWarning)]  # none shown
    warned = serial["warnings"].map(len) > 0
    assert 40 < warned.sum() < 160 and serial["refused"].notna().any()
    for row in serial.itertuples():
        assert list(row.warnings) == _per_design_warnings(row)
    clustered = run(WARNED, tmp_path / "cluster", client=client, chunk_size=64)
    pd.testing.assert_frame_equal(serial, clustered)
    assert summarize(tmp_path / "cluster")["warned"] == warned.sum()
    from velosim.cli import run as cli

    toml = tmp_path / "warned.toml"
    toml.write_text('kind = "stability"\n[sample]\nn = 200\nseed = 4\n[sample.normal]\n'
                    'IByy = { mean = 11.9, std = 0.5 }\nmB = { mean = 30.0, std = 20.0 }\n')
    capsys.readouterr()
    assert cli(["sweep", str(toml), "--out", str(tmp_path / "cli"), "--workers", "0",
                "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""                              # no line per design
    assert json.loads(captured.out)["warned"] == warned.sum()


def test_on_a_two_worker_cluster_every_design_equals_the_serial_run(tmp_path, client):
    serial = run(SAMPLE, tmp_path / "serial", workers=0, chunk_size=7)
    clustered = run(SAMPLE, tmp_path / "cluster", client=client, chunk_size=7)
    assert len(part_files(tmp_path / "cluster")) == 6
    pd.testing.assert_frame_equal(serial, clustered)     # bit for bit
    grid = run(GRID, tmp_path / "grid", client=client, chunk_size=4)
    _assert_equals_single_design_path(grid)


def test_local_workers_write_their_chunks_and_remote_ones_return_them(tmp_path, client,
                                                                     monkeypatch):
    """Workers on this machine write their chunks into the dataset; workers elsewhere (not
    seeing the driver's files) hand their tables to the driver: the same dataset either way."""
    from velosim.sweep import execute, runner

    assert execute._workers_are_local(client)
    written_by_driver = []
    real_write_chunk = runner.write_chunk
    monkeypatch.setattr(runner, "write_chunk", lambda *a: (written_by_driver.append(a[1]),
                                                           real_write_chunk(*a)))
    local = run(SAMPLE, tmp_path / "local", client=client, chunk_size=7)
    assert written_by_driver == []
    monkeypatch.setattr(execute, "_workers_are_local", lambda client: False)
    remote = run(SAMPLE, tmp_path / "remote", client=client, chunk_size=7)
    assert sorted(written_by_driver) == list(range(6))
    pd.testing.assert_frame_equal(local, remote)
    assert [p.name for p in part_files(tmp_path / "local")] == \
        [p.name for p in part_files(tmp_path / "remote")]


def test_eigenvalues_on_a_speed_grid(tmp_path):
    spec = {**GRID, "vary": {"c": {"values": [0.05, 0.08]}},
            "stability": {"speeds": {"start": 0.0, "stop": 10.0, "num": 11}, "v_max": 12.0}}
    df = run(spec, tmp_path / "out", workers=0)
    bike = load_bicycle("benchmark")
    for row in df.itertuples():
        ev = np.asarray(row.eigenvalues_re) + 1j * np.asarray(row.eigenvalues_im)
        ref = companion_eigenvalues(bike.replace(c=row.c), np.linspace(0, 10, 11))
        np.testing.assert_allclose(ev.reshape(11, 4), ref, atol=1e-10)


def test_a_refused_grid_design_is_a_one_line_error(tmp_path):
    # each value alone is valid, together they make the rear frame's inertia tensor
    # indefinite in the x-z plane (IBxx IBzz = 21.16 < IBxz^2 = 25): refused when that design
    # is reached, in one line
    spec = {"kind": "stability", "vary": {"IBxz": {"values": [2.4, 5.0]},
                                          "IBzz": {"values": [2.8, 2.3]}}}
    with pytest.raises(ParameterError) as exc:
        run(spec, tmp_path / "out", workers=0)
    assert "design 3" in str(exc.value) and "\n" not in str(exc.value)


def test_dataset_files_carry_the_spec_and_version(tmp_path):
    out = tmp_path / "out"
    report = sweep(GRID, out, workers=0, chunk_size=5)
    files = part_files(out)
    assert [f.name for f in files] == [f"part-{i:06d}.parquet" for i in range(4)]
    meta = pq.read_metadata(files[0]).metadata
    assert meta[b"velosim.version"] == __version__.encode()
    assert meta[b"velosim.sweep.digest"] == report.digest.encode()
    document = json.loads(meta[b"velosim.sweep.spec"])
    assert document["spec"]["vary"] == GRID["vary"]
    assert document["resolved"]["base"]["c"] == 0.08
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["n_designs"] == 18 and manifest["chunk_size"] == 5
    lazy = read_results(out, lazy=True)
    assert lazy.count_rows() == 18
    assert lazy.to_table(filter=ds.field("c") > 0.1).num_rows == 6   # c = 0.112, 0.14


def test_rerun_skips_finished_chunks_and_a_changed_spec_is_refused(tmp_path):
    out = tmp_path / "out"
    first = sweep(GRID, out, workers=0, chunk_size=5)
    assert first.computed_designs == 18
    part_files(out)[1].unlink()                       # as if the run had stopped there
    again = sweep(GRID, out, workers=0)
    assert (again.resumed_designs, again.computed_designs) == (13, 5)
    df = read_results(out)
    assert list(df["design"]) == list(range(18))
    changed = {**GRID, "vary": {**GRID["vary"], "c": {"start": 0.0, "stop": 0.15, "num": 6}}}
    with pytest.raises(ParameterError, match=r"another sweep .*vary\.c"):
        sweep(changed, out, workers=0)
    with pytest.raises(ParameterError, match="v_max"):
        sweep({**GRID, "stability": {"v_max": 15.0}}, out, workers=0)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ParameterError, match=r"notes\.txt"):
        sweep(GRID, tmp_path / "other", workers=0)

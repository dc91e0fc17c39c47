"""The batched validation (`validate_table`) agrees with the per-design path (`Bicycle`) on every
check: the same refusal (field, value, expected, message) or the same warning texts, design by
design, over grids that cross every check's boundary, random samples and Hypothesis tables."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velosim.errors import ParameterError, VelosimWarning
from velosim.params import BENCHMARK_FIELDS, Bicycle, load_bicycle
from velosim.params.table_validation import validate_table
from velosim.params.validation import PLAUSIBLE

BASE = load_bicycle("benchmark").to_dict()


def per_design(row, uncertainties=None, strict=False):
    """(the ParameterError Bicycle raises or None, the VelosimWarning texts it issues)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            Bicycle(**row, uncertainties=dict(uncertainties or {}), strict=strict)
        except ParameterError as exc:
            return exc, []
    return None, [str(w.message) for w in caught if issubclass(w.category, VelosimWarning)]


def assert_agree(table, uncertainties=None, strict=False):
    """Every row of ``table`` (name -> array) judged alike by both paths; the counts of
    refused and warned rows."""
    got = validate_table(table, uncertainties, strict=strict)
    n = len(table["w"])
    assert got.n == n
    for i in range(n):
        row = {k: float(table[k][i]) for k in BENCHMARK_FIELDS}
        error, warned = per_design(row, uncertainties, strict)
        mine = got.errors.get(i)
        if error is None:
            assert mine is None, (row, mine)
        else:
            assert mine is not None, (row, error)
            assert (mine.field, repr(mine.value), mine.expected, str(mine)) == \
                (error.field, repr(error.value), error.expected, str(error))
        assert got.warnings.get(i, []) == warned, row
    assert got.valid.tolist() == [i not in got.errors for i in range(n)]
    return len(got.errors), len(got.warnings)


def _table(rows):
    return {k: np.array([r[k] for r in rows]) for k in BENCHMARK_FIELDS}


def _boundary_rows():
    """The benchmark with each parameter at and past every bound of every check."""
    rows = [dict(BASE)]
    for name, (lo, hi, _) in PLAUSIBLE.items():
        for v in (lo, hi, lo - 1e-9 * max(1, abs(lo)), hi + 1e-9 * max(1, abs(hi)),
                  -1.0, 0.0, math.nextafter(hi, math.inf), math.nextafter(lo, -math.inf)):
            rows.append({**BASE, name: v})
    for name in BENCHMARK_FIELDS:
        for v in (math.nan, math.inf, -math.inf):
            rows.append({**BASE, name: v})
    for lam in (math.pi / 2, -math.pi / 2, math.nextafter(math.pi / 2, 0), 1.5, -1.5):
        rows.append({**BASE, "lam": lam})
    # the triangle inequalities' relative slack (1e-9): just inside, at, just past
    wheel = [{"IRyy": 2 * BASE["IRxx"] * (1 + e)} for e in (0.0, 0.5e-9, 1e-9, 2e-9)]
    frame = [{"IByy": 12.0 * (1 + e)} for e in (0.0, 0.5e-9, 1e-9, 2e-9)]
    wheel += [
             {"IRyy": 2 * BASE["IRxx"] * (1 + 2e-9)}, {"IRyy": 0.5}, {"IFyy": 0.9},
             {"IRxx": 0.0}, {"IFyy": 0.0}, {"IRyy": 0.5, "IFyy": 0.0},
             {"IRyy": 0.5, "IFyy": 0.9}]
    frame += [{"IBxz": 5.0}, {"IBxz": -5.0}, {"IBxz": math.sqrt(9.2 * 2.8)}, {"IByy": 0.0},
             {"IByy": 1e-9}, {"IByy": 12.0}, {"IByy": 13.0}, {"IHyy": 0.5}, {"IHxz": 0.02},
             {"IBzz": 0.0, "IBxz": 0.0}, {"IByy": 13.0, "IHyy": 0.5},
             {"IRyy": 0.5, "IByy": 13.0, "IHyy": 0.5}, {"IRyy": 0.5, "IBxz": 5.0},
             {"IByy": 13.0, "IHxz": 0.02}, {"IByy": 0.0, "IHyy": -1e-3},
             {"IHxx": 0.0, "IHxz": 0.0}]
    rows += [{**BASE, **change} for change in wheel + frame]
    return rows


def test_every_check_at_and_past_its_bounds():
    refused, warned = assert_agree(_table(_boundary_rows()))
    assert refused > 100 and warned > 10          # both kinds of outcome exercised


def test_with_uncertainties_and_strict():
    rows = _boundary_rows()
    unc = {"IRyy": 0.05, "IRxx": 0.001, "IByy": 1.0, "IHyy": 0.01}
    assert_agree(_table(rows), unc)
    refused, warned = assert_agree(_table(rows), unc, strict=True)
    assert warned == 0 and refused > 100
    with pytest.raises(ParameterError, match="uncertainties"):
        validate_table(_table(rows), {"bogus": 1.0})
    with pytest.raises(ParameterError, match="IByy uncertainty"):
        validate_table(_table(rows), {"IByy": -1.0})


def test_a_grid_over_inertia_and_geometry():
    grid = np.meshgrid(np.linspace(-3.0, 6.0, 10), np.linspace(-1.0, 14.0, 9),
                       np.linspace(-0.2, 3.2, 6), np.linspace(-0.1, 0.4, 5), indexing="ij")
    ixz, iyy, izz, ryy = (g.ravel() for g in grid)
    table = {k: np.full(ixz.size, v) for k, v in BASE.items()}
    table.update(IBxz=ixz, IByy=iyy, IBzz=izz, IRyy=ryy)
    refused, warned = assert_agree(table)
    assert 0 < refused < ixz.size and warned > 100


def test_random_samples_cross_every_check():
    rng = np.random.default_rng(7)
    n = 3000
    table = {}
    for name in BENCHMARK_FIELDS:
        v = BASE[name]
        scale = abs(v) if v else 0.05
        table[name] = v + scale * rng.normal(0.0, 0.6, n)
    table["lam"] = rng.uniform(-1.8, 1.8, n)
    table["IByy"] = rng.uniform(-2.0, 16.0, n)
    table["IRyy"] = rng.uniform(0.0, 0.3, n)
    spoiled = rng.integers(0, n, 40)
    table["mH"][spoiled[:20]] = np.nan
    table["zB"][spoiled[20:]] = rng.choice([np.inf, -np.inf, 1e300], 20)
    refused, warned = assert_agree(table)
    assert 0 < refused < n and warned > 50


def test_scalars_broadcast_and_bad_tables():
    got = validate_table({**BASE, "c": np.array([0.08, -20.0])})
    assert got.n == 2 and list(got.errors) == [1] and got.errors[1].field == "c"
    assert validate_table(BASE).n == 1
    with pytest.raises(ParameterError, match="mB"):
        validate_table({k: v for k, v in BASE.items() if k != "mB"})
    with pytest.raises(ParameterError, match="one length"):
        validate_table({**BASE, "c": np.zeros(2), "w": np.ones(3)})
    with pytest.raises(ParameterError, match="numbers"):
        validate_table({**BASE, "c": np.array(["a", "b"])})


_VALUE = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-20.0, 20.0), st.sampled_from([0.0, -0.0, 1e-300, 5e-324]))


@settings(max_examples=150, derandomize=True, deadline=None, database=None)
@given(st.lists(st.dictionaries(st.sampled_from(BENCHMARK_FIELDS), _VALUE, max_size=4),
                min_size=1, max_size=8))
def test_hypothesis_tables_agree(changes):
    assert_agree(_table([{**BASE, **c} for c in changes]))

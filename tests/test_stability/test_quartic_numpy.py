"""The NumPy evaluation of the quartic solver (one bicycle, no Numba) against the compiled one:
the same roots bit for bit, on the speed grids users sweep, on random quartics (degenerate,
non-finite and overflowing ones among them) and in the same mode order."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velosim.params import builtin_bicycles, load_bicycle
from velosim.stability import (
    benchmark_matrices,
    companion_eigenvalues,
    eigenvalues,
    quartic,
    quartic_numpy,
)
from velosim.stability.eigen import speed_polynomial


def _same_bits(a, b) -> np.ndarray:
    """Elementwise: the same complex double, bit for bit (NaN equal to NaN)."""
    a, b = np.asarray(a, complex), np.asarray(b, complex)
    same = (a.real.view(np.int64) == b.real.view(np.int64)) \
        & (a.imag.view(np.int64) == b.imag.view(np.int64))
    return same | (np.isnan(a) & np.isnan(b))


def test_complex_tolerance_is_the_compiled_one():
    assert quartic_numpy.COMPLEX_TOL == quartic.COMPLEX_TOL


@pytest.mark.parametrize("name", sorted(builtin_bicycles()))
@pytest.mark.parametrize("grade", [0.0, 0.3, -0.2])
def test_one_bicycle_sweeps_equal_the_compiled_kernel_bit_for_bit(name, grade):
    bike = load_bicycle(name)
    t = speed_polynomial(benchmark_matrices(bike), bike.g, grade)
    # the bench's sweep, a fine grid through the double root v_d, backwards, the valid range
    for v in (np.linspace(0.0, 10.0, 50_000), np.linspace(0.6, 0.8, 20_001),
              np.linspace(-10.0, 0.0, 5_001), np.linspace(0.0, 40.0, 4_001)):
        ours = quartic_numpy.speed_quartic_roots(t, v)
        compiled = quartic.speed_quartic_roots(t, v)
        assert ours.shape == compiled.shape == (v.size, 4)
        assert np.all(_same_bits(ours, compiled))


def test_eigenvalues_keep_the_shapes_and_the_reference_values(bike):
    assert eigenvalues(bike, 5.0).shape == (4,)
    assert eigenvalues(bike, np.zeros((2, 3))).shape == (2, 3, 4)
    v = np.linspace(0.0, 10.0, 1001)
    ref = companion_eigenvalues(bike, v)
    scale = np.maximum(np.abs(ref).max(axis=-1, keepdims=True), 1.0)
    assert np.all(np.abs(eigenvalues(bike, v) - ref) <= 1e-12 * scale)


_wide = st.floats(-1e6, 1e6, allow_nan=False).flatmap(
    lambda x: st.sampled_from([x, 0.0, x * 1e-200, x * 1e200, np.inf, np.nan]))


@settings(max_examples=300, derandomize=True, deadline=None, database=None)
@given(st.lists(st.lists(_wide, min_size=5, max_size=5), min_size=1, max_size=40))
def test_random_quartics_equal_the_compiled_kernel_bit_for_bit(rows):
    coeffs = np.array(rows, dtype=float)
    compiled = quartic.quartic_roots(coeffs)
    ours = quartic_numpy.order_modes(quartic_numpy.quartic_roots(*coeffs.T))
    assert np.all(_same_bits(ours, compiled)), coeffs


def test_degenerate_quartics_equal_the_compiled_kernel():
    coeffs = np.array([np.real(np.poly(r)) for r in (
        [1.0, 1.0, 2.0, 2.0], [1j, -1j, 1j, -1j], [0.0, 0.0, 0.0, 0.0], [3.0, 3.0, 3.0, 3.0],
        [0.5 + 3j, 0.5 - 3j, -1.0, -1.0], [-1e-3, 2e-3, -4e2, 7e2])]
        + [[0.0, 1.0, 2.0, 3.0, 4.0], [1.0, np.nan, 0, 0, 0], [1e-300, 1e300, 1, 1, 1]])
    compiled = quartic.quartic_roots(coeffs)
    ours = quartic_numpy.order_modes(quartic_numpy.quartic_roots(*coeffs.T))
    assert np.all(_same_bits(ours, compiled))


def test_one_bicycle_needs_no_numba():
    """``eigenvalues`` of one bicycle imports neither Numba nor SciPy (a fast start)."""
    import subprocess
    import sys

    code = ("import sys; from velosim.params import load_bicycle; "
            "from velosim.stability import eigen_sweep; "
            "eigen_sweep(load_bicycle('benchmark'), [1.0, 5.0]); "
            "print(sorted(m for m in ('numba', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_eigenvalues_take_either_path_with_the_same_bits(bike):
    """``eigenvalues`` takes the compiled kernel for many speeds by default and NumPy for few
    (or as ``compiled`` says): the same roots either way."""
    v = np.linspace(0.0, 10.0, 3_001)
    numpy_path = eigenvalues(bike, v, compiled=False)
    assert np.all(_same_bits(numpy_path, eigenvalues(bike, v, compiled=True)))
    assert np.all(_same_bits(numpy_path, eigenvalues(bike, v)))
    t = speed_polynomial(benchmark_matrices(bike), bike.g, 0.0)
    assert np.all(_same_bits(numpy_path, quartic_numpy.speed_quartic_roots(t, v)))
    assert np.all(_same_bits(eigenvalues(bike, v[:10]), quartic.speed_quartic_roots(t, v[:10])))


def test_the_eig_command_needs_no_numba(tmp_path):
    """``velosim eig`` of 50,000 speeds (a process for one sweep) imports no Numba."""
    import subprocess
    import sys

    code = ("import sys; from velosim.cli import run; "
            f"rc = run(['eig', '--speeds', '0:10:50000', '--out', {str(tmp_path / 'e.npz')!r}]); "
            "print(rc, 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.split()[-2:] == ["0", "False"]

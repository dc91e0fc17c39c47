"""The lean/steer quartic's roots for one bicycle at many speeds, in NumPy alone (no Numba).

The algorithm of ``velosim.stability.quartic`` (read its docstring: the speed polynomial, the
scaling by a power of two, Ferrari's resolvent, Newton's method on the two quadratic factors
after Orellana & De Michele 2020, the quadratics solved without cancellation, the mode order of
``eigen.sort_modes``), evaluated with array operations over all the speeds at once: every
branch of the compiled scalar code becomes a ``numpy.where`` on the same expressions in the
same order, so the roots are those of the compiled kernels to the last bit or two (the tests
hold the two to 1e-13).

Why a second evaluation: the compiled kernels pay for themselves over many designs (the sweep,
``design_eigenvalues``), but importing Numba and loading the kernels' cache costs about a second
of start-up, which for one bicycle is 20-50 times the work (50,000 speeds take some 20 ms
here). ``eigenvalues`` (one bicycle: ``velosim eig``, the plots, a notebook) uses this path.
"""

from __future__ import annotations

import math

import numpy as np

#: As ``velosim.stability.quartic.COMPLEX_TOL`` (equal: tested; not imported, which would
#: import Numba).
COMPLEX_TOL = 1e-9

_NEWTON_STEPS = 6
_EPS = 2.220446049250313e-16


def _libm(func, x: np.ndarray, where: np.ndarray) -> np.ndarray:
    """``func`` (``math.cbrt``, ``math.acos``, ``math.cos``: the C library's, as the compiled
    kernels call them) on ``x[where]``, 0 elsewhere. NumPy's own ``cbrt`` and ``arccos`` are
    correctly rounded more often, so they differ from the C library's in the last bit now and
    then; with these the roots are the compiled kernels' bit for bit (about 4 ms per 50,000
    values)."""
    out = np.zeros(x.shape)
    picked = x[where]
    out[where] = np.fromiter(map(func, picked.tolist()), float, picked.size)
    return out


def _largest_cubic_root(b2, b1, b0):
    """Largest real root of y^3 + b2 y^2 + b1 y + b0 (``quartic._largest_cubic_root``)."""
    s = b2 / 3.0
    p = b1 - 3.0 * s * s
    q = b0 - s * b1 + 2.0 * s * s * s
    disc = 0.25 * q * q + p * p * p / 27.0
    one_real = disc > 0.0
    a = -np.copysign(_libm(math.cbrt, 0.5 * np.abs(q) + np.sqrt(np.where(one_real, disc, 0.0)),
                           one_real), q)
    t_one = np.where(a != 0.0, a - p / (3.0 * np.where(a != 0.0, a, 1.0)), 0.0)
    r = np.sqrt(np.maximum(-p / 3.0, 0.0))
    r3 = r * r * r
    c = np.where(r > 0.0, -0.5 * q / np.where(r > 0.0, r3, 1.0), 0.0)
    c = np.minimum(1.0, np.maximum(-1.0, c))
    three = ~one_real
    t_three = 2.0 * r * _libm(math.cos, _libm(math.acos, c, three) / 3.0, three)
    return np.where(one_real, t_one, t_three) - s


def _residual(a, b, c, d, al1, be1, al2, be2):
    return (np.abs(al1 + al2 - a) + np.abs(be1 + be2 + al1 * al2 - b)
            + np.abs(al1 * be2 + al2 * be1 - c) + np.abs(be1 * be2 - d))


def _factor(a, b, c, d):
    """(al1, be1, al2, be2) of x^4 + a x^3 + b x^2 + c x + d (``quartic._factor``)."""
    h = 0.25 * a
    p = b - 6.0 * h * h
    q = c - 2.0 * b * h + 8.0 * h * h * h
    r = d - c * h + b * h * h - 3.0 * h * h * h * h
    y = _largest_cubic_root(-0.5 * p, -r, 0.5 * p * r - 0.125 * q * q)
    m = np.sqrt(np.maximum(2.0 * y - p, 0.0))
    k_from_q = np.where(m > 0.0, 0.5 * q / np.where(m > 0.0, m, 1.0), 0.0)
    k_from_r = np.copysign(np.sqrt(np.maximum(y * y - r, 0.0)), q)
    best = np.full(np.shape(a), np.inf)
    al1, be1, al2, be2 = (np.zeros(np.shape(a)) for _ in range(4))
    for k in (k_from_q, k_from_r):
        f1, g1 = 2.0 * h - m, h * h - m * h + y + k
        f2, g2 = 2.0 * h + m, h * h + m * h + y - k
        res = _residual(a, b, c, d, f1, g1, f2, g2)
        better = res < best
        best = np.where(better, res, best)
        al1, be1 = np.where(better, f1, al1), np.where(better, g1, be1)
        al2, be2 = np.where(better, f2, al2), np.where(better, g2, be2)
    # Newton's method as in the compiled loop; an element stops for good once its residual is
    # at rounding level, the determinant vanishes or a step no longer lowers the residual
    tol = 4.0 * _EPS * (1.0 + np.abs(a) + np.abs(b) + np.abs(c) + np.abs(d))
    active = np.ones(np.shape(a), dtype=bool)
    for _ in range(_NEWTON_STEPS):
        active &= ~(best <= tol)
        if not active.any():
            break
        F1 = al1 + al2 - a
        F2 = be1 + be2 + al1 * al2 - b
        F3 = al1 * be2 + al2 * be1 - c
        F4 = be1 * be2 - d
        r2 = -F2 + al1 * F1
        r3 = -F3 + be1 * F1
        r4 = -F4
        da = al2 - al1
        db = be2 - be1
        det = da * (al2 * be1 - al1 * be2) + db * db
        active &= (det != 0.0) & np.isfinite(det)
        det = np.where(active, det, 1.0)
        x1 = (r2 * (al2 * be1 - al1 * be2) - r3 * (be1 - be2) + r4 * (al1 - al2)) / det
        x2 = (da * (r3 * be1 - al1 * r4) - db * (r2 * be1 - r4)) / det
        x4 = (da * (al2 * r4 - r3 * be2) - db * (r4 - r2 * be2)) / det
        x3 = -F1 - x1
        n1, m1, n2, m2 = al1 + x1, be1 + x2, al2 + x3, be2 + x4
        res = _residual(a, b, c, d, n1, m1, n2, m2)
        active &= res < best
        best = np.where(active, res, best)
        al1, be1 = np.where(active, n1, al1), np.where(active, m1, be1)
        al2, be2 = np.where(active, n2, al2), np.where(active, m2, be2)
    return al1, be1, al2, be2


def _quadratic_roots(al, be, scale, out, i: int) -> None:
    """Both roots of x^2 + al x + be, times ``scale``, into out[..., i] and out[..., i + 1]
    (``quartic._quadratic_roots``; real and imaginary parts set apart, so that a real root
    keeps the sign of its zero imaginary part and of a zero real part)."""
    hh = -0.5 * al
    disc = hh * hh - be
    real = disc >= 0.0
    r1 = hh + np.copysign(np.sqrt(np.where(real, disc, 0.0)), hh)
    r2 = np.where(r1 != 0.0, be / np.where(r1 != 0.0, r1, 1.0), 0.0)
    im = np.sqrt(np.where(real, 0.0, -disc))
    out.real[..., i] = np.where(real, r1 * scale, hh * scale)
    out.imag[..., i] = np.where(real, 0.0, im * scale)
    out.real[..., i + 1] = np.where(real, r2 * scale, hh * scale)
    out.imag[..., i + 1] = np.where(real, 0.0, -im * scale)


def quartic_roots(a4, a3, a2, a1, a0) -> np.ndarray:
    """The four roots (..., 4) of a4 x^4 + ... + a0, arrays broadcast together, unordered
    (two per quadratic factor); NaN where a coefficient is not finite, a4 is 0 or the roots
    overflow (``quartic.quartic_roots_into``)."""
    with np.errstate(all="ignore"):  # the lanes masked out compute what they like
        return _quartic_roots(a4, a3, a2, a1, a0)


def _quartic_roots(a4, a3, a2, a1, a0) -> np.ndarray:
    a4, a3, a2, a1, a0 = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                               for x in (a4, a3, a2, a1, a0)))
    ok = np.isfinite(a4) & np.isfinite(a3) & np.isfinite(a2) & np.isfinite(a1) \
        & np.isfinite(a0) & (a4 != 0.0)
    r = 1.0 / np.where(ok, a4, 1.0)
    a, b, c, d = a3 * r, a2 * r, a1 * r, a0 * r
    ok &= np.isfinite(a) & np.isfinite(b) & np.isfinite(c) & np.isfinite(d)
    # x = 2^e z, e = max over the coefficients of ceil(exponent / k) (exact scaling)
    e = np.full(a.shape, -1075, dtype=np.int64)
    for coef, k in ((a, 1), (b, 2), (c, 3), (d, 4)):
        exponent = np.frexp(np.where(ok, coef, 0.0))[1].astype(np.int64)
        e = np.where(ok & (coef != 0.0), np.maximum(e, -((-exponent) // k)), e)
    zero = ok & (e == -1075)
    e = np.where(ok & ~zero, e, 0)
    s = np.ldexp(1.0, e)
    inv = 1.0 / s
    inv2 = inv * inv
    normal = (-250 <= e) & (e <= 250)
    a = np.where(normal, a * inv, np.ldexp(a, -e))
    b = np.where(normal, b * inv2, np.ldexp(b, -2 * e))
    c = np.where(normal, c * inv2 * inv, np.ldexp(c, -3 * e))
    d = np.where(normal, d * inv2 * inv2, np.ldexp(d, -4 * e))
    al1, be1, al2, be2 = _factor(a, b, c, d)
    out = np.empty((*a.shape, 4), dtype=complex)
    _quadratic_roots(al1, be1, s, out, 0)
    _quadratic_roots(al2, be2, s, out, 2)
    out[zero] = 0.0
    out[~ok] = complex(np.nan, np.nan)
    return out


def order_modes(ev: np.ndarray) -> np.ndarray:
    """Eigenvalues (..., 4) ordered [caster, capsize, weave, weave] (``quartic.order_modes``,
    the rules of ``eigen.sort_modes``): the same sorting network on every row at once, moving
    slot numbers, then one gather."""
    absz = np.abs(ev)
    scale = np.maximum(np.maximum(np.maximum(np.maximum(1.0, absz[..., 0]), absz[..., 1]),
                                  absz[..., 2]), absz[..., 3])
    re = ev.real
    im = ev.imag
    are = np.abs(re)
    big = 4.0 * scale + np.maximum(np.maximum(are[..., 0], are[..., 1]),
                                   np.maximum(are[..., 2], are[..., 3])) + 1.0
    is_complex = np.abs(im) > COMPLEX_TOL * scale[..., None]
    sign = np.where(im > 0, 1.0, np.where(im < 0, -1.0, 0.0))
    tilt = 1e-12 * scale[..., None] * sign
    keys = np.where(is_complex, re + big[..., None] - tilt, re - tilt)
    k = [keys[..., j] for j in range(4)]
    slot = [np.full(scale.shape, j, dtype=np.intp) for j in range(4)]
    for i, j in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):
        swap = k[j] < k[i]
        k[i], k[j] = np.where(swap, k[j], k[i]), np.where(swap, k[i], k[j])
        slot[i], slot[j] = np.where(swap, slot[j], slot[i]), np.where(swap, slot[i], slot[j])
    order = np.stack(slot, axis=-1)
    out = np.take_along_axis(ev, order, axis=-1)
    pair_first = (np.count_nonzero(is_complex, axis=-1) == 2) & (out[..., 0].real
                                                                   > out[..., 2].real)
    if np.any(pair_first):
        out[pair_first] = out[pair_first][:, [2, 3, 0, 1]]
    return out


def speed_quartic_roots(table: np.ndarray, speeds) -> np.ndarray:
    """Roots in mode order, shape ``speeds.shape + (4,)``, of one design's quartic with
    speed-polynomial coefficients ``table`` (9,) (``quartic.speed_quartic_roots``)."""
    t = np.asarray(table, dtype=float)
    v = np.asarray(speeds, dtype=float)
    v2 = v * v
    with np.errstate(all="ignore"):  # overflow gives NaN roots, which the caller reports
        roots = quartic_roots(t[0], t[1] * v, t[2] + t[3] * v2, (t[4] + t[5] * v2) * v,
                              t[6] + (t[7] + t[8] * v2) * v2)
        return order_modes(roots)

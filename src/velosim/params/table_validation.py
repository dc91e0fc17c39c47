"""The checks of `velosim.params.validation` applied to a table of designs at once (NumPy).

`validate_table` answers, for every row of a table of the 26 benchmark parameters, what
constructing ``Bicycle(**row)`` would do, without constructing it: the ``ParameterError`` it
raises (the first error, in the same order: a value that is not finite, the signs and
plausible ranges, the steer axis tilt, then the wheels' and the frames' inertia), or the
``VelosimWarning`` texts it issues. Each check is decided by NumPy over the whole table; the
messages of the few rows that fail one are built by the same functions the per-design path
uses (`velosim.params.validation`), so they are the same text. A frame's x-z eigenvalues come
from the same LAPACK routine, stacked (``numpy.linalg.eigvalsh``), so they are the same bits.
A design study of 10^5 designs validates in milliseconds instead of seconds.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from velosim.errors import ParameterError
from velosim.params.bicycle import BENCHMARK_FIELDS
from velosim.params.validation import (
    FRAMES,
    PLAUSIBLE,
    POSITIVE,
    TILT,
    TRIANGLE_RTOL,
    WHEELS,
    Finding,
    finite_error,
    frame_names,
    frame_tensor_error,
    frame_triangle_warning,
    frame_yy_warning,
    plausible_error,
    positive_error,
    strict_error,
    tilt_error,
    uncertainty_findings,
    wheel_moment_error,
    wheel_triangle_warning,
)


@dataclass(frozen=True)
class TableValidation:
    """What the validation says of each of ``n`` designs (rows 0..n-1).

    ``errors``: row -> the ``ParameterError`` that ``Bicycle(**row)`` raises (the design is
    refused); ``warnings``: row -> the one-line texts of the ``VelosimWarning``s it issues, for
    the designs that are not refused and have any.
    """

    n: int
    errors: dict[int, ParameterError]
    warnings: dict[int, list[str]]

    @property
    def valid(self) -> np.ndarray:
        """(n,) bool: True where the design is not refused."""
        ok = np.ones(self.n, dtype=bool)
        ok[list(self.errors)] = False
        return ok


def _columns(table: Mapping[str, object]) -> dict[str, np.ndarray]:
    """The 26 parameters as float arrays of one length (scalars broadcast)."""
    cols = {}
    for name in BENCHMARK_FIELDS:
        if name not in table:
            raise ParameterError(name, None, "a column of the table (all 26 benchmark "
                                 "parameters are required)")
        try:
            cols[name] = np.asarray(table[name], dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(name, "a column", "numbers") from None
    try:
        arrays = np.broadcast_arrays(*cols.values())
    except ValueError:
        raise ParameterError("table", {k: v.shape for k, v in cols.items()},
                             "columns of one length") from None
    if arrays[0].ndim > 1:
        raise ParameterError("table", arrays[0].shape, "one-dimensional columns")
    return {k: np.atleast_1d(v) for k, v in zip(cols, arrays, strict=True)}


def validate_table(table: Mapping[str, object], uncertainties: Mapping[str, float] | None = None,
                   *, strict: bool = False, source: str | None = None) -> TableValidation:
    """Validate every row of ``table`` as ``Bicycle(**row, uncertainties=..., strict=...)``.

    Parameters
    ----------
    table : mapping of str to array_like
        The 26 benchmark parameters (`BENCHMARK_FIELDS`), each an array of the designs' values
        or a scalar shared by all (a dict of arrays, a DataFrame, a structured array's fields).
    uncertainties : mapping, optional
        Standard uncertainties shared by every design (as a measured file states them); an
        invalid mapping is refused for the whole table (``ParameterError``).
    strict : bool
        Every warning an error, as for `Bicycle`.
    source : str, optional
        Prefix of every message, as `Bicycle`'s ``origin``.

    Returns
    -------
    TableValidation
    """
    cols = _columns(table)
    unc = dict(uncertainties or {})
    unknown = sorted(set(map(str, unc)) - set(BENCHMARK_FIELDS))
    if unknown:
        raise ParameterError("uncertainties", unknown, "keys that are benchmark parameter "
                             "names", source)
    for bad in uncertainty_findings(unc):
        raise bad.error(source)
    n = cols["w"].size
    found = _Findings(n, source)
    for name in BENCHMARK_FIELDS:          # check_number, in Bicycle's field order
        v = cols[name]
        found.refuse(~np.isfinite(v), lambda i, name=name, v=v: finite_error(name, float(v[i])))
    for name, (lo, hi, _) in PLAUSIBLE.items():     # range_findings, in its order
        v = cols[name]
        if name in POSITIVE:
            positive = v > 0.0
            found.refuse(~positive, lambda i, name=name, v=v: positive_error(name, float(v[i])))
        else:
            positive = np.ones(n, dtype=bool)
        found.refuse(positive & ~((lo <= v) & (v <= hi)),
                     lambda i, name=name, v=v: plausible_error(name, float(v[i])))
    lam = cols["lam"]
    found.refuse(~((TILT[0] < lam) & (lam < TILT[1])), lambda i: tilt_error(float(lam[i])))
    _inertia(cols, unc, found)
    return found.result(strict)


def _inertia(cols: dict[str, np.ndarray], unc: Mapping[str, float], found: _Findings) -> None:
    """inertia_findings over the rows not refused so far (wheels, then frames)."""
    for body, xx, yy in WHEELS:
        ixx, iyy = cols[xx], cols[yy]
        positive = (ixx > 0.0) & (iyy > 0.0)
        found.refuse(~positive, lambda i, body=body, xx=xx, yy=yy, ixx=ixx, iyy=iyy:
                     wheel_moment_error(body, xx, yy, float(ixx[i]), float(iyy[i])))
        found.warn(positive & (iyy - 2.0 * ixx > TRIANGLE_RTOL * iyy),
                   lambda i, body=body, xx=xx, yy=yy, ixx=ixx, iyy=iyy:
                   wheel_triangle_warning(unc, body, xx, yy, float(ixx[i]), float(iyy[i])))
    for body, b in FRAMES:
        rows = np.flatnonzero(found.open)
        ixx, iyy, izz, ixz = (cols[name][rows] for name in frame_names(b))
        block = np.empty((rows.size, 2, 2))
        block[:, 0, 0], block[:, 0, 1], block[:, 1, 0], block[:, 1, 1] = ixx, ixz, ixz, izz
        xz = np.linalg.eigvalsh(block)              # the per-design path's LAPACK call, stacked
        definite = np.all(xz > 0.0, axis=1)
        iyy_positive = iyy > 0.0
        p = np.sort(np.column_stack([xz, iyy]), axis=1)
        missed = p[:, 2] > (p[:, 0] + p[:, 1]) * (1.0 + TRIANGLE_RTOL)

        def moments(j, ixx=ixx, iyy=iyy, izz=izz, ixz=ixz):
            return (float(ixx[j]), float(iyy[j]), float(izz[j]), float(ixz[j]))

        def at(i, rows=rows):       # row i's place among the rows checked here (sorted)
            return int(np.searchsorted(rows, i))

        found.refuse(_mask(found.n, rows, ~definite), lambda i, body=body, b=b, m=moments,
                     xz=xz, at=at: frame_tensor_error(body, b, m(at(i)), xz[at(i)].tolist()))
        found.warn(_mask(found.n, rows, definite & ~iyy_positive),
                   lambda i, body=body, b=b, m=moments, at=at: frame_yy_warning(body, b, m(at(i))))
        found.warn(_mask(found.n, rows, definite & iyy_positive & missed),
                   lambda i, body=body, b=b, m=moments, p=p, at=at: frame_triangle_warning(
                       unc, body, b, m(at(i)), *(float(x) for x in p[at(i)])))


def _mask(n: int, rows: np.ndarray, selected: np.ndarray) -> np.ndarray:
    out = np.zeros(n, dtype=bool)
    out[rows[selected]] = True
    return out


class _Findings:
    """The findings of the rows so far: the first error of each refused row, the warnings of
    the others (in the per-design path's order)."""

    def __init__(self, n: int, source: str | None):
        self.n = n
        self.source = source
        self.open = np.ones(n, dtype=bool)        # rows with no error yet
        self.errors: dict[int, Finding] = {}
        self.warnings: dict[int, list[Finding]] = {}

    def refuse(self, failed: np.ndarray, finding) -> None:
        """Rows ``failed`` (among the open ones) refused with ``finding(row)``."""
        rows = np.flatnonzero(failed & self.open)
        for i in rows.tolist():
            self.errors[i] = finding(i)
        self.open[rows] = False

    def warn(self, failed: np.ndarray, finding) -> None:
        for i in np.flatnonzero(failed & self.open).tolist():
            self.warnings.setdefault(i, []).append(finding(i))

    def result(self, strict: bool) -> TableValidation:
        errors = {i: f.error(self.source) for i, f in self.errors.items()}
        warned = {i: w for i, w in self.warnings.items() if i not in errors}
        if strict:
            errors.update({i: strict_error(w[0], self.source) for i, w in warned.items()})
            warned = {}
        return TableValidation(self.n, dict(sorted(errors.items())),
                               {i: [f.message(self.source) for f in w]
                                for i, w in sorted(warned.items())})

"""``kind = "stability"``: weave and capsize speeds and the self-stable range of every design.

Varied and sampled names are the 26 benchmark parameters (`velosim.params.BENCHMARK_FIELDS`,
SI units, ``lam`` in rad); the base design is ``bicycle``. ``[stability]`` settings:
``v_max`` (m/s, the upper end of the search, default 20), ``grade`` (rad, default 0) and
``speeds`` (``{ start, stop, num }`` or ``{ values = [...] }``, m/s: the eigenvalues there
too, columns ``eigenvalues_re`` and ``eigenvalues_im``, speed-major lists of 4 per speed in
mode order caster, capsize, weave, weave).

A chunk's designs are validated all at once by `velosim.params.table_validation.validate_table`
(the checks, severities and messages of constructing `velosim.params.Bicycle` for each, on
NumPy arrays: microseconds per design where the constructor takes ~60), then all the valid
ones go through the batched kernels at once
(`velosim.stability.critical.design_critical_speeds`, `design_eigenvalues`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from velosim.errors import ParameterError
from velosim.params import BENCHMARK_FIELDS, load_bicycle
from velosim.params.table_validation import validate_table
from velosim.stability.critical import RESULTS, design_critical_speeds
from velosim.stability.eigen import design_eigenvalues
from velosim.sweep.kinds import (
    axis_error,
    check_names,
    load_for,
    refusal,
    with_file_distributions,
)
from velosim.sweep.spec import SweepSpec, parse_axis

OPTION_KEYS = {"v_max", "grade", "speeds"}
MAX_SPEEDS = 1000
#: Axis values validated at once when a spec is prepared (bounded memory for long axes).
_BLOCK = 65536


def _options(spec: SweepSpec) -> dict[str, Any]:
    opts = spec.options
    for key in opts:
        if key not in OPTION_KEYS:
            raise ParameterError(f"stability.{key}", opts[key], "one of the keys "
                                 + ", ".join(sorted(OPTION_KEYS)), source=spec.source)
    v_max = opts.get("v_max", 20.0)
    if isinstance(v_max, bool) or not isinstance(v_max, int | float) \
            or not math.isfinite(v_max) or not 0.0 < v_max <= 1000.0:
        raise ParameterError("stability.v_max", v_max, "a search limit in (0, 1000] m/s",
                             source=spec.source)
    grade = opts.get("grade", 0.0)
    if isinstance(grade, bool) or not isinstance(grade, int | float) \
            or not math.isfinite(grade) or abs(grade) >= math.pi / 2:
        raise ParameterError("stability.grade", grade, "a road gradient in (-pi/2, pi/2) rad",
                             source=spec.source)
    speeds = None
    if "speeds" in opts:
        axis = parse_axis("speeds", opts["speeds"], spec.source)
        speeds = np.array(axis.values, dtype=float)
        if speeds.dtype == object or speeds.size > MAX_SPEEDS or np.any(speeds < 0):
            raise ParameterError("stability.speeds", list(axis.values)[:3],
                                 f"at most {MAX_SPEEDS} speeds >= 0 m/s", source=spec.source)
    return {"v_max": float(v_max), "grade": float(grade), "speeds": speeds}


def prepare(spec: SweepSpec):
    opts = _options(spec)
    bike = load_for(spec, load_bicycle, spec.bicycle)
    base = bike.to_dict()
    if "from" in spec.raw.get("sample", {}):
        from velosim.sweep.uncertainties import read_uncertainties

        path = spec.resolve(spec.raw["sample"]["from"])
        nominal = load_for(spec, load_bicycle, path).to_dict()
        spec = with_file_distributions(spec, nominal, read_uncertainties(path))
    known = set(BENCHMARK_FIELDS)
    check_names(spec, known, "benchmark parameter")
    for axis in spec.axes:     # each value alone on the base design: refused before any run
        for start in range(0, len(axis.values), _BLOCK):
            block = np.array(axis.values[start:start + _BLOCK], dtype=float)
            errors = validate_table({**base, axis.name: block}).errors
            if errors:
                raise axis_error(spec, axis.name, next(iter(errors.values())))
    payload = {"base": base, **opts}
    identity = {"base": base, "v_max": opts["v_max"], "grade": opts["grade"],
                "speeds": None if opts["speeds"] is None else opts["speeds"].tolist()}
    return spec, payload, identity


def evaluate(payload: dict, values: dict[str, np.ndarray], spec: SweepSpec) -> dict:
    n = values["design"].size
    table = {k: np.full(n, v) for k, v in payload["base"].items()}
    for name in spec.names:
        table[name] = np.asarray(values[name], dtype=float)
    checked = validate_table(table)
    refused: list[str | None] = [None] * n
    for i, exc in checked.errors.items():      # the first refused design of a grid raises
        refused[i] = refusal(spec, values["design"][i], exc)
    ok = checked.valid
    valid = {k: v[ok] for k, v in table.items()}
    found = design_critical_speeds(valid, payload["grade"], payload["v_max"])
    out: dict[str, Any] = {}
    for name in RESULTS:
        column = np.full(n, np.nan)
        column[ok] = found[name]
        out[name] = column
    speeds = payload["speeds"]
    if speeds is not None:
        ev = design_eigenvalues({k: v[:, None] for k, v in valid.items()}, speeds,
                                payload["grade"]).reshape(int(ok.sum()), speeds.size * 4)
        nan_row = np.full(speeds.size * 4, np.nan)
        rows = iter(ev)
        pairs = [next(rows) if good else None for good in ok]
        out["eigenvalues_re"] = [nan_row if z is None else z.real for z in pairs]
        out["eigenvalues_im"] = [nan_row if z is None else z.imag for z in pairs]
    out["refused"] = refused
    out["warnings"] = checked.warnings      # {row: texts} of the designs with any
    return out

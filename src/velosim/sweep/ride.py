"""``kind = "ride"``: the full model ridden through a scenario, design by design.

Varied and sampled names are scenario keys (docs/scenario.md), dotted as the scenario file
nests them: ``duration``, ``seed``, ``rider.target_speed``, ``initial.speed``,
``route[1].grade``, ``rider.path.offset``, ``bicycle`` (text: a bicycle name or file), ... Each
design is the base scenario with those keys set, validated by
`velosim.scenario.schema.parse_scenario` and ridden by `velosim.scenario.ride.ride` (the
compiled loop ``velosim ride`` runs), so its summary is bit for bit that of ``velosim ride``
on the same scenario (`velosim.scenario.ride.ride_summary`; ``wall_time_s`` aside).

Columns: ``status``, ``time_s``, ``distance_m``, ``mean_speed_m_s``, ``max_abs_roll_deg``,
``wall_time_s``, ``surfaces`` (the summary's per-surface comfort, as JSON) and
``a_w_seat_z.<surface>`` for each surface of the base route (NaN where not ridden 2 s).
``[ride]`` settings: ``scenario`` (a scenario file, default the built-in demo). The spec's
``bicycle``, when given, replaces the scenario's.
"""

from __future__ import annotations

import copy
import json
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from velosim.errors import ParameterError, VelosimError
from velosim.sweep.kinds import axis_error, check_names, recorded_warnings, refusal
from velosim.sweep.spec import SweepSpec, read_toml
from velosim.text.toml import loads as toml_loads

OPTION_KEYS = {"scenario"}
SUMMARY_NUMBERS = ("time_s", "distance_m", "mean_speed_m_s", "max_abs_roll_deg", "wall_time_s")
DEMO_SOURCE = "velosim/scenario/data/demo.toml"
_PART = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_]*)(?P<index>(\[\d+\])*)$")


@dataclass(frozen=True)
class RidePayload:
    scenario: dict[str, Any]   # the base scenario's table (TOML as read, bicycle replaced)
    source: str
    base_dir: Path | None
    surfaces: tuple[str, ...]


def _read_scenario(spec: SweepSpec) -> tuple[dict, str, Path | None]:
    name = spec.options.get("scenario", "demo")
    if not isinstance(name, str) or not name.strip():
        raise ParameterError("ride.scenario", name, "a scenario file or \"demo\"",
                             source=spec.source)
    if name == "demo":
        text = (resources.files("velosim.scenario") / "data" / "demo.toml").read_text("utf-8")
        return toml_loads(text, DEMO_SOURCE), DEMO_SOURCE, None
    path = Path(spec.resolve(name))
    return read_toml(path, "the scenario"), str(path), path.parent


def set_key(table: dict, dotted: str, value: Any) -> None:
    """Set ``dotted`` (``rider.path.offset``, ``route[1].grade``) in a scenario table; missing
    tables are created, a missing array element is an error (KeyError with the reason)."""
    parts = dotted.split(".")
    node: Any = table
    for n, part in enumerate(parts):
        m = _PART.match(part)
        if m is None:
            raise KeyError(f"{part!r} is not a key or key[index]")
        key, last = m.group("key"), n == len(parts) - 1
        indices = [int(i) for i in re.findall(r"\[(\d+)\]", m.group("index"))]
        if not indices and last:
            if not isinstance(node, dict):
                raise KeyError(f"{key!r} is set inside a value that is not a table")
            node[key] = value
            return
        if not isinstance(node, dict):
            raise KeyError(f"{key!r} is looked up inside a value that is not a table")
        node = node.setdefault(key, {}) if not indices else node.get(key)
        for j, i in enumerate(indices):
            if not isinstance(node, list) or i >= len(node):
                raise KeyError(f"{key} has no element [{i}]")
            if last and j == len(indices) - 1:
                node[i] = value
                return
            node = node[i]


def _design_scenario(payload: RidePayload, changes: dict[str, Any]):
    from velosim.scenario.schema import parse_scenario

    data = copy.deepcopy(payload.scenario)
    for key, value in changes.items():
        try:
            set_key(data, key, value)
        except KeyError as exc:
            raise ParameterError(key, value, f"a scenario key ({exc.args[0]})") from None
    return parse_scenario(data, payload.source, payload.base_dir)


def prepare(spec: SweepSpec):
    from velosim.scenario.ride import build_model

    for key in spec.options:
        if key not in OPTION_KEYS:
            raise ParameterError(f"ride.{key}", spec.options[key], "one of the keys "
                                 + ", ".join(sorted(OPTION_KEYS)), source=spec.source)
    if "from" in spec.raw.get("sample", {}):
        raise ParameterError("sample.from", spec.raw["sample"]["from"], "normal = {...} or "
                             "uniform = {...} (a ride sweep draws from no bicycle file)",
                             source=spec.source)
    data, source, base = _read_scenario(spec)
    if spec.bicycle_given:
        data["bicycle"] = spec.resolve(spec.bicycle)
    names = set(spec.names)
    numeric = {a.name for a in spec.axes if not isinstance(a.values[0], str)}
    check_names(spec, names, "scenario key", numeric | {d.name for d in spec.distributions})
    payload = RidePayload(data, source, base, ())
    try:
        base_scenario = _design_scenario(payload, {})
    except ParameterError as exc:
        raise ParameterError(exc.field, exc.value, exc.expected, source=exc.source) from None
    for axis in spec.axes:   # each value alone on the base scenario: refused before any run
        for value in axis.values:
            try:    # its warnings are its designs' (their warnings column), not shown here
                with recorded_warnings():
                    _design_scenario(payload, {axis.name: _scenario_value(value, axis.integer)})
            except ParameterError as exc:
                raise axis_error(spec, axis.name, exc) from None
    for dist in spec.distributions:
        try:
            with recorded_warnings():
                _design_scenario(payload, {dist.name: dist.a})
        except ParameterError as exc:
            if exc.field == dist.name and "scenario key" in exc.expected:
                raise ParameterError(f"sample.{dist.law}.{dist.name}", dist.name,
                                     exc.expected, source=spec.source) from None
    surfaces = tuple(build_model(base_scenario).route.surface_names)
    payload = RidePayload(data, source, base, surfaces)
    return spec, payload, {"scenario": data, "surfaces": list(surfaces)}


def evaluate(payload: RidePayload, values: dict[str, np.ndarray], spec: SweepSpec) -> dict:
    from velosim.scenario.ride import ride, ride_summary

    n = values["design"].size
    integers = {a.name for a in spec.axes if a.integer}
    out: dict[str, Any] = {"status": [None] * n}
    out.update({k: np.full(n, np.nan) for k in SUMMARY_NUMBERS})
    out["surfaces"] = [None] * n
    out.update({f"a_w_seat_z.{s}": np.full(n, np.nan) for s in payload.surfaces})
    out["refused"] = [None] * n
    out["warnings"] = [[] for _ in range(n)]
    for i in range(n):
        changes = {name: _scenario_value(values[name][i], name in integers)
                   for name in spec.names}
        try:
            with recorded_warnings() as texts:    # the ride loads the design's bicycle
                summary = ride_summary(ride(_design_scenario(payload, changes)))
        except VelosimError as exc:    # a value refused, a file it names missing, ...
            out["refused"][i] = refusal(spec, values["design"][i], exc)
            continue
        out["warnings"][i] = texts
        out["status"][i] = summary["status"]
        for k in SUMMARY_NUMBERS:
            out[k][i] = summary[k]
        out["surfaces"][i] = json.dumps(summary["surfaces"], sort_keys=True)
        for s in payload.surfaces:
            if s in summary["surfaces"]:
                out[f"a_w_seat_z.{s}"][i] = summary["surfaces"][s]["a_w_seat_z"]
    return out


def _scenario_value(value: Any, integer: bool) -> Any:
    """A design's value as the scenario file would hold it (an integer for an integer axis)."""
    if isinstance(value, str):
        return value
    return int(value) if integer else float(value)

"""The kinds of study and what every kind shares: preparing a sweep and evaluating a chunk.

A kind module (`velosim.sweep.stability`, `.comfort`, `.ride`) provides

- ``prepare(spec) -> (spec, payload, identity)``: load the base design and whatever the
  evaluation needs (the payload, sent once to every worker), check every parameter name and
  every axis value on the base design (one-line errors before anything runs), and say what
  identifies the results beyond the spec's text (``identity``: the base design's values, the
  roads' samples, ...);
- ``evaluate(payload, values, spec) -> columns``: the results of a chunk of designs
  (``values``: `velosim.sweep.designs.design_values`), computed by the single-design path of
  the core (or its batched kernels) design by design; a design the validation refuses is
  raised as `DesignRefused` in a grid, and given a ``refused`` reason when sampled; the
  validation's warnings of each design (``velosim.errors.VelosimWarning``: one-line texts) are
  its ``warnings`` (``columns["warnings"]``: a list of texts per design, or a dict {row:
  texts} of the designs with any; a list column, empty when none), recorded rather than
  shown, so that a sweep says the same in this process and on any worker and stderr is not
  flooded per design.
"""

from __future__ import annotations

import contextlib
import importlib
import threading
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from velosim import __version__
from velosim.errors import ParameterError, VelosimError, VelosimWarning
from velosim.sweep.designs import design_values
from velosim.sweep.spec import Distribution, SweepSpec, digest

KIND_MODULES = {"stability": "velosim.sweep.stability", "comfort": "velosim.sweep.comfort",
                "ride": "velosim.sweep.ride"}


class DesignRefused(Exception):
    """A design of a grid that the validation refuses (plain args: it travels from a worker).

    ``args = (design, field, value, expected)`` for a refused parameter (all text but the
    design number), ``(design, message)`` for another one-line error (a file it names).
    """

    def __str__(self) -> str:
        design, *rest = self.args
        if len(rest) == 1:
            return f"design {design}: {rest[0]}"
        key, value, expected = rest
        return f"design {design}: {key} = {value}: expected {expected}"

    @classmethod
    def from_error(cls, design: int, exc: VelosimError) -> DesignRefused:
        if isinstance(exc, ParameterError):
            return cls(int(design), str(exc.field), repr(exc.value), str(exc.expected))
        return cls(int(design), str(exc))

    def as_error(self, source: str) -> VelosimError:
        """The one-line error the driver reports, naming the spec and the design."""
        design, *rest = self.args
        if len(rest) == 1:
            return RefusedDesignError(f"{source}: design {design}: {rest[0]}")
        key, value, expected = rest
        return ParameterError(f"design {design}: {key}", _Shown(value), expected, source=source)


class RefusedDesignError(VelosimError):
    """A grid design failed with a one-line error that is not a parameter's (a missing file)."""


class _Shown(str):
    """A value already shown (repr) on the worker: printed as is."""

    def __repr__(self) -> str:
        return str(self)


@dataclass(frozen=True)
class Job:
    """A prepared sweep: the spec, what the workers need, and what identifies the results."""

    spec: SweepSpec
    payload: Any
    identity: dict

    @property
    def document(self) -> dict:
        """The canonical content of the sweep: its digest says whether two runs are one."""
        raw = {k: v for k, v in self.spec.raw.items() if k not in ("name", "description")}
        return {"spec": raw, "resolved": self.identity, "velosim": __version__,
                "distributions": [[d.name, d.law, d.a, d.b, d.origin]
                                  for d in self.spec.distributions]}

    @property
    def digest(self) -> str:
        return digest(self.document)


def kind_module(kind: str):
    return importlib.import_module(KIND_MODULES[kind])


def prepare(spec: SweepSpec) -> Job:
    """Check a spec against its kind and load what it needs (see the module docstring)."""
    spec, payload, identity = kind_module(spec.kind).prepare(spec)
    return Job(spec, payload, identity)


def evaluate_chunk(job: Job, start: int, stop: int):
    """The results of designs ``start..stop-1`` as a pyarrow Table (design, values, results),
    or the `DesignRefused` of a grid design the validation refuses (returned, not raised: a
    refusal is an answer, not a task failure for the cluster to log)."""
    import pyarrow as pa

    values = design_values(job.spec, start, stop)
    try:
        results = kind_module(job.spec.kind).evaluate(job.payload, values, job.spec)
    except DesignRefused as refused:
        return refused
    columns = {"design": values["design"]}
    columns.update({name: values[name] for name in job.spec.names})
    columns.update(results)
    texts = columns.pop("warnings")
    table = {k: _arrow(v) for k, v in columns.items()}
    table["warnings"] = _text_lists(texts, values["design"].size)
    return pa.table(table)


def _text_lists(texts, n: int):
    """The warnings column: a list of texts per design, from a list of n lists or from a
    dict {row: texts} of the rows with any (built from offsets: no Python list per design)."""
    import pyarrow as pa

    if not isinstance(texts, dict):
        return pa.array(texts, type=pa.list_(pa.string()))
    counts = np.zeros(n + 1, dtype=np.int32)
    flat: list[str] = []
    for row in sorted(texts):
        counts[row + 1] = len(texts[row])
        flat.extend(texts[row])
    return pa.ListArray.from_arrays(pa.array(np.cumsum(counts, dtype=np.int32)),
                                    pa.array(flat, type=pa.string()))


def _arrow(values):
    """A column with a type every chunk shares (a chunk of all-None text is still text)."""
    import pyarrow as pa

    if isinstance(values, np.ndarray) and values.dtype != object:
        return pa.array(values)
    items = list(values)
    if all(v is None for v in items):   # (pyarrow makes text of all-None lists slowly: 8 ms
        return pa.nulls(len(items), pa.string())  # for 1,563, the most a stability chunk's time)
    if all(v is None or isinstance(v, str) for v in items):
        return pa.array(items, type=pa.string())
    return pa.array([np.asarray(v, dtype=float) for v in items], type=pa.list_(pa.float64()))


# ----------------------------------------------------------------------- helpers for the kinds
#: catch_warnings swaps process-wide state: one recorder at a time (a threaded worker may
#: run several chunks at once; velosim's own clusters have single-threaded workers). A ride
#: design holds it for its ride (which loads its bicycle); the compiled loops hold the GIL
#: (no ``nogil``), so threads of one worker lose little by it.
_RECORDING = threading.Lock()
#: The other warnings passed on so far (category, text, file, line): each shown once per
#: process, as Python's default filter would (the registry it uses for that is cleared every
#: time ``catch_warnings`` changes the filters, that is for every design).
_PASSED_ON: set[tuple] = set()


@contextlib.contextmanager
def recorded_warnings() -> Iterator[list[str]]:
    """The texts of the ``VelosimWarning``s issued inside, recorded instead of shown (in the
    list yielded, filled when the block ends, also when it raises); other warnings (a
    ``VelosimNote``, a library's) are passed on, each shown once per process."""
    texts: list[str] = []
    with _RECORDING:
        caught: list[warnings.WarningMessage] = []
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", VelosimWarning)
                yield texts
        finally:
            for w in caught:
                if issubclass(w.category, VelosimWarning):
                    texts.append(str(w.message))
                    continue
                key = (w.category, str(w.message), w.filename, w.lineno)
                if key not in _PASSED_ON:
                    _PASSED_ON.add(key)
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def check_names(spec: SweepSpec, known: set[str], what: str, numeric: set[str] | None = None
                ) -> None:
    """Every varied and sampled name is known; sampled ones (and text values) numeric."""
    numeric = known if numeric is None else numeric
    for axis in spec.axes:
        if axis.name not in known:
            raise ParameterError(f"vary.{axis.name}", list(axis.values)[:3],
                                 f"a {what}: one of " + ", ".join(sorted(known)),
                                 source=spec.source)
        if isinstance(axis.values[0], str) and axis.name in numeric:
            raise ParameterError(f"vary.{axis.name}", list(axis.values)[:3], "numbers",
                                 source=spec.source)
        if not isinstance(axis.values[0], str) and axis.name not in numeric:
            raise ParameterError(f"vary.{axis.name}", list(axis.values)[:3], "text values",
                                 source=spec.source)
    for dist in spec.distributions:
        if dist.name not in numeric:
            raise ParameterError(f"sample.{dist.law}.{dist.name}", dist.name,
                                 f"a numeric {what}: one of " + ", ".join(sorted(numeric)),
                                 source=spec.source)


def with_file_distributions(spec: SweepSpec, nominal: dict[str, float],
                            sigma: dict[str, float]) -> SweepSpec:
    """The spec with a normal distribution (nominal, sigma) for every parameter of a file that
    has an uncertainty and is neither varied nor sampled otherwise (sorted by name)."""
    taken = set(spec.names)
    extra = tuple(Distribution(name, "normal", float(nominal[name]), float(s), "file")
                  for name, s in sorted(sigma.items())
                  if s > 0.0 and name not in taken and name in nominal)
    return replace(spec, distributions=spec.distributions + extra)


def refusal(spec: SweepSpec, design: int, exc: VelosimError) -> str:
    """The ``refused`` text of a sampled design; raises `DesignRefused` for a grid design."""
    if not spec.sampled:
        raise DesignRefused.from_error(design, exc)
    if isinstance(exc, ParameterError):
        return f"{exc.field} = {exc.value!r}: expected {exc.expected}"
    return str(exc)


def axis_error(spec: SweepSpec, name: str, exc: ParameterError) -> ParameterError:
    """An axis value refused on the base design, named as the spec names it."""
    return ParameterError(f"vary.{name}", exc.value, f"{exc.expected} ({exc.field} of the "
                          "base design with this value)" if exc.field != name else exc.expected,
                          source=spec.source)


def load_for(spec: SweepSpec, loader, value: str):
    """``loader(value)`` (a bicycle, a vibration set, ...), a ParameterError that names no file
    naming the spec."""
    try:
        return loader(spec.resolve(value))
    except ParameterError as exc:
        raise ParameterError(exc.field, exc.value, exc.expected,
                             source=exc.source or spec.source) from None

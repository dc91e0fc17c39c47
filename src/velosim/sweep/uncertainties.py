"""Measured parameters with their uncertainties, for ``[sample] from = "file"``.

A BicycleParameters ``<Name>Benchmark.txt`` file gives each benchmark parameter as
``name = nominal+/-uncertainty`` (BicycleParameters' `uncertainties`-package notation, one
standard deviation). The nominal values are read by velosim's own loader
(`velosim.params.load_bicycle`, which checks the file); this module reads the uncertainties
beside them. Several comma-separated measurements on one line are averaged by that loader;
their uncertainty is then that of the mean of independent measurements, sqrt(sum s_i^2) / k.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from velosim.errors import DataFileError
from velosim.sweep.spec import read_file

_GROUPED = re.compile(r"^\((?P<inner>[^()]*)\)\s*(?:[eE](?P<exp>[-+]?\d+))?$")


def read_uncertainties(path: str | Path) -> dict[str, float]:
    """Parameter name -> standard uncertainty (0 where none is given) of a ``.txt`` file."""
    p = Path(path)
    if p.suffix.lower() != ".txt":
        raise DataFileError(str(p), "sample.from: expected a BicycleParameters "
                            "<Name>Benchmark.txt file of 'name = value+/-uncertainty' lines")
    text = read_file(p, "the parameter file")
    out: dict[str, float] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line or "=" not in line:
            continue   # the nominal loader reports malformed lines
        name, rhs = (part.strip() for part in line.split("=", 1))
        sigmas = []
        for item in rhs.split(","):
            item, scale = item.strip(), 1.0
            grouped = _GROUPED.match(item)     # (value+/-uncertainty)e-3
            if grouped is not None:
                item = grouped.group("inner")
                scale = 10.0 ** int(grouped.group("exp") or 0)
            _, sep, unc = item.partition("+/-")
            try:
                sigma = float(unc) if sep else 0.0
            except ValueError:
                sigma = math.nan
            if not (math.isfinite(sigma) and sigma >= 0.0):
                raise DataFileError(str(p), f"{name}: uncertainty {unc.strip()!r} is not a "
                                    "finite number >= 0", lineno)
            sigmas.append(sigma * scale)
        out[name] = math.sqrt(sum(s * s for s in sigmas)) / len(sigmas)
    return out

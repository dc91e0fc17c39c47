"""An eigenvalue sweep over speeds as a result object: named columns with units, a DataFrame,
a notebook table.

``eigen_sweep(bike, speeds)`` is ``eigenvalues(bike, speeds)`` (the quartic at every speed at
once) kept together with its speeds, grade and bicycle, in the mode order of ``MODE_NAMES`` (caster,
capsize, weave, weave; Meijaard 2007 Fig. 3). Below the double-root speed the two weave roots
are real; above it they are a complex pair, upper imaginary part first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from velosim.params.bicycle import Bicycle
from velosim.stability.eigen import MODE_NAMES, eigenvalues

#: Column label of each eigenvalue slot (the two weave roots are told apart by 1 and 2).
SLOT_NAMES: tuple[str, ...] = ("caster", "capsize", "weave1", "weave2")


@dataclass(frozen=True)
class EigenSweep:
    """Eigenvalues of the lean/steer equations at each speed.

    Attributes
    ----------
    bicycle : str
        Name of the bicycle.
    speeds : ndarray, shape (n,)
        Forward speeds, m/s.
    eigenvalues : ndarray of complex, shape (n, 4)
        Eigenvalues, 1/s, columns in the order of :attr:`modes`.
    grade : float
        Road gradient, rad.
    """

    bicycle: str
    speeds: np.ndarray
    eigenvalues: np.ndarray
    grade: float = 0.0

    modes: tuple[str, ...] = MODE_NAMES

    def columns(self) -> dict[str, np.ndarray]:
        """``speed`` and the real and imaginary part of each slot (``caster_re``, ...)."""
        out = {"speed": np.asarray(self.speeds, dtype=float)}
        for j, slot in enumerate(SLOT_NAMES):
            out[f"{slot}_re"] = self.eigenvalues[:, j].real
            out[f"{slot}_im"] = self.eigenvalues[:, j].imag
        return out

    def units(self) -> dict[str, str]:
        """Unit of every column of :meth:`columns`."""
        return {name: ("m/s" if name == "speed" else "1/s") for name in self.columns()}

    def to_dataframe(self):
        """A pandas DataFrame of :meth:`columns` with ``attrs["units"]``, the modes, the
        bicycle and the grade (pandas is optional: ``pip install 'velosim[pandas]'``)."""
        from velosim.tabular import to_dataframe

        return to_dataframe(self.columns(), self.units(),
                            attrs={"bicycle": self.bicycle, "grade_rad": float(self.grade),
                                   "modes": list(self.modes)})

    def _repr_html_(self) -> str:
        from velosim.tabular import html_table, preview_rows

        rows = [[float(self.speeds[i]), *self.eigenvalues[i]]
                for i in preview_rows(len(self.speeds))]
        return html_table(f"eigenvalues of {self.bicycle} (1/s), {len(self.speeds)} speeds",
                          ["speed (m/s)", *SLOT_NAMES], rows)


def eigen_sweep(bike: Bicycle, speeds, grade: float = 0.0, *,
                compiled: bool | None = None) -> EigenSweep:
    """The eigenvalues of ``bike`` at ``speeds`` (m/s, 1-D) as an :class:`EigenSweep`
    (``compiled``: as for `eigenvalues`).

    Examples
    --------
    >>> from velosim.params import load_bicycle
    >>> sweep = eigen_sweep(load_bicycle("benchmark"), [4.0, 5.0])
    >>> sweep.columns()["weave1_re"].round(4).tolist()
    [0.4133, -0.7753]
    """
    v = np.atleast_1d(np.asarray(speeds, dtype=float))
    return EigenSweep(bike.name, v, eigenvalues(bike, v, grade, compiled=compiled),
                      float(grade))

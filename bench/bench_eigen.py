"""Stability kernels against BicycleParameters and velosim's own reference path, in one run.

Run: python bench/bench_eigen.py [--designs N]

1. Eigenvalues of the benchmark bicycle at 10,000 speeds: velosim's compiled quartic solver
   (`velosim.stability.eigenvalues`), its LAPACK companion-matrix reference, and
   BicycleParameters' ``Meijaard2007Model.calc_eigen`` and ``Bicycle.eig`` (target: >= 100x
   faster than ``Bicycle.eig``). The script checks that all agree.
2. Critical speeds (weave, capsize, self-stable range) of 100,000 designs on one core
   (`design_critical_speeds`; target <= 100 us per design, 100,000 designs <= 10 s), against
   the single-design reference `critical_speeds` and against what a BicycleParameters user
   does (it has no critical-speed function): ``calc_eigen`` over a speed grid and the sign
   changes of the largest real part, per design. Both baselines are timed on a sample of the
   designs and their per-design time compared.

On a shared machine the medians are under load: the ratios (all measured in this run,
interleaved) are the figures to read.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from velosim.params import BENCHMARK_FIELDS, load_bicycle
from velosim.stability import (
    companion_eigenvalues,
    critical_speeds,
    design_critical_speeds,
    eigenvalues,
)

N_SPEEDS = 10_000
REPEATS = 7


def interleaved_medians(funs, repeats=REPEATS):
    """Median wall time of each function, run in turn (so that load on a shared machine falls
    on all of them alike), after one warm-up call each; returns (medians, results)."""
    results = [fun() for fun in funs]
    times: list[list[float]] = [[] for _ in funs]
    for _ in range(repeats):
        for i, fun in enumerate(funs):
            t0 = time.perf_counter()
            fun()
            times[i].append(time.perf_counter() - t0)
    return [statistics.median(t) for t in times], results


def _max_diff(a, b) -> float:
    return max(float(np.max(np.abs(np.sort_complex(x) - np.sort_complex(np.asarray(y)))))
               for x, y in zip(a[::97], b[::97], strict=True))


def eigenvalue_sweep(bike, bp, model) -> None:
    speeds = np.linspace(0.0, 10.0, N_SPEEDS)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "bicycles" / "Bench" / "Parameters"
        folder.mkdir(parents=True)
        (folder / "BenchBenchmark.txt").write_text(
            "".join(f"{k} = {v!r}\n" for k, v in bike.to_dict().items()))
        classic = bp.Bicycle("Bench", pathToData=tmp)
        (t_ours, t_ref, t_model, t_classic), (ours, ref, theirs, theirs2) = \
            interleaved_medians([
                lambda: eigenvalues(bike, speeds),
                lambda: companion_eigenvalues(bike, speeds),
                lambda: model.calc_eigen(v=speeds)[0],
                lambda: classic.eig(speeds)[0],
            ])
    print(f"eigenvalue sweep, benchmark bicycle, {N_SPEEDS} speeds, median of {REPEATS}:")
    rows = [("velosim eigenvalues (compiled quartic)", t_ours),
            ("velosim companion_eigenvalues (LAPACK, reference)", t_ref),
            ("BicycleParameters Meijaard2007Model.calc_eigen", t_model),
            ("BicycleParameters Bicycle.eig", t_classic)]
    for label, t in rows:
        ratio = "" if t is t_ours else f"   {t / t_ours:6.1f}x the time of velosim"
        print(f"  {label:<52} {t * 1e3:8.2f} ms{ratio}")
    back = []
    for _ in range(21):     # velosim alone: its caches not flushed by the peers' calls
        t0 = time.perf_counter()
        eigenvalues(bike, speeds)
        back.append(time.perf_counter() - t0)
    t_back = statistics.median(back)
    print(f"  {'velosim eigenvalues, 21 calls back to back':<52} {t_back * 1e3:8.2f} ms")
    print(f"  target: Bicycle.eig / velosim >= 100: {t_classic / t_ours:.0f} interleaved, "
          f"{t_classic / t_back:.0f} against velosim back to back")
    print(f"  max |difference| vs companion {_max_diff(ours, ref):.1e}, vs calc_eigen "
          f"{_max_diff(ours, theirs):.1e}, vs Bicycle.eig {_max_diff(ours, theirs2):.1e}")


def _designs(n: int) -> dict[str, np.ndarray]:
    """n valid designs: the benchmark over a grid of trail x steer-axis tilt."""
    base = load_bicycle("benchmark").to_dict()
    side = int(np.ceil(np.sqrt(n)))
    c, lam = np.meshgrid(np.linspace(-0.02, 0.2, side), np.linspace(0.05, 1.0, side))
    values = {k: np.full(side * side, v) for k, v in base.items()}
    values["c"], values["lam"] = c.ravel(), lam.ravel()
    return {k: v[:n] for k, v in values.items()}


def _bp_critical_speeds(model, params, v):
    """What a BicycleParameters user does: calc_eigen on a grid, sign changes of max Re."""
    model.parameter_set.parameters.update(params)
    ev = model.calc_eigen(v=v)[0]
    top = ev.real.max(axis=-1)
    return v[1:][np.diff(np.sign(top)) != 0]


def critical_speed_batch(n: int, bp_model) -> None:
    designs = _designs(n)
    design_critical_speeds({k: v[:10] for k, v in designs.items()})   # compile / load cache
    t0 = time.perf_counter()
    found = design_critical_speeds(designs)
    t_batch = time.perf_counter() - t0
    sample = np.linspace(0, n - 1, 25).astype(int)
    base = load_bicycle("benchmark")
    bikes = [base.replace(c=float(designs["c"][i]), lam=float(designs["lam"][i]))
             for i in sample]
    t0 = time.perf_counter()
    refs = [critical_speeds(b) for b in bikes]
    t_ref = (time.perf_counter() - t0) / len(bikes)
    v = np.linspace(0.0, 20.0, 4001)[1:]
    t0 = time.perf_counter()
    for b in bikes[:10]:
        _bp_critical_speeds(bp_model, b.to_dict(), v)
    t_bp = (time.perf_counter() - t0) / 10
    worst = 0.0
    for i, ref in zip(sample, refs, strict=True):
        for got, want in ((found["weave"][i], ref.weave), (found["capsize"][i], ref.capsize)):
            if want is not None:
                worst = max(worst, abs(got - want))
    per = t_batch / n
    print(f"critical speeds of {n:,} designs (benchmark, trail x steer-axis tilt), one core:")
    print(f"  velosim design_critical_speeds       {t_batch:8.2f} s   {per * 1e6:8.2f} us/design")
    print(f"  velosim critical_speeds (reference)  {t_ref * n:8.1f} s*  {t_ref * 1e6:8.0f} "
          f"us/design   {t_ref / per:6.0f}x the time")
    print(f"  BicycleParameters calc_eigen + sign  {t_bp * n:8.1f} s*  {t_bp * 1e6:8.0f} "
          f"us/design   {t_bp / per:6.0f}x the time")
    print("  (* extrapolated from 25 and 10 designs timed in this run)")
    print(f"  target <= 100 us/design: {per * 1e6:.1f} us; 100,000 designs in "
          f"{per * 1e5:.2f} s; max |weave, capsize - reference| on the sample {worst:.1e} m/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--designs", type=int, default=100_000)
    args = parser.parse_args()

    import bicycleparameters as bp
    from bicycleparameters.models import Meijaard2007Model
    from bicycleparameters.parameter_sets import Meijaard2007ParameterSet

    bike = load_bicycle("benchmark")
    model = Meijaard2007Model(Meijaard2007ParameterSet(dict(bike.to_dict(), v=0.0), True))
    eigenvalue_sweep(bike, bp, model)
    assert set(BENCHMARK_FIELDS) <= set(model.parameter_set.parameters)
    critical_speed_batch(args.designs, model)


if __name__ == "__main__":
    main()

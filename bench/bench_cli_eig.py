"""`velosim eig --json` for 50,000 speeds, whole process, against BicycleParameters.

Run: python bench/bench_cli_eig.py
In the same run, interleaved (so that load on a shared machine falls on all alike), each a
whole process started from scratch (interpreter, imports, work):

- ``velosim eig --bicycle benchmark --speeds 0:10:50000 --json`` (7.5 MB of JSON written to a
  file), and the same with ``--out sweep.npz``;
- BicycleParameters: a Python process that imports it, builds its ``Meijaard2007Model`` of the
  same bicycle and calls ``calc_eigen`` over the same speeds (and writes nothing: a
  conservative comparison for velosim, which also writes its result);

and, in this process, BicycleParameters' ``calc_eigen`` loop alone (imports and start-up not
counted: the most conservative comparison). The issue's target is the whole-process ratio,
>= 5x. Every process runs with its bytecode cached, as after any install (the benchmark's
child processes do not inherit PYTHONDONTWRITEBYTECODE; the warm-up call writes the cache).

Prints the medians, the ratios and the load average; checks that the JSON's eigenvalues
equal BicycleParameters'.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench_eigen import interleaved_medians  # bench/ is on the path when run as a script

N_SPEEDS = 50_000
REPEATS = 7

_PEER_SCRIPT = """
import numpy as np
from bicycleparameters.models import Meijaard2007Model
from bicycleparameters.parameter_sets import Meijaard2007ParameterSet
from velosim.params import load_bicycle
values = dict(load_bicycle("benchmark").to_dict(), v=0.0)
model = Meijaard2007Model(Meijaard2007ParameterSet(values, True))
model.calc_eigen(v=np.linspace(0.0, 10.0, {n}))
"""


def main() -> None:
    from bicycleparameters.models import Meijaard2007Model
    from bicycleparameters.parameter_sets import Meijaard2007ParameterSet

    from velosim.params import load_bicycle

    bike = load_bicycle("benchmark")
    speeds = np.linspace(0.0, 10.0, N_SPEEDS)
    model = Meijaard2007Model(Meijaard2007ParameterSet(dict(bike.to_dict(), v=0.0), True))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory() as tmp:
        out_json = Path(tmp) / "eig.json"
        out_npz = Path(tmp) / "eig.npz"
        argv = [sys.executable, "-m", "velosim", "eig", "--bicycle", "benchmark", "--speeds",
                f"0:10:{N_SPEEDS}"]

        def cli_json():
            with open(out_json, "wb") as fh:
                subprocess.run([*argv, "--json"], stdout=fh, check=True, env=env)

        def cli_npz():
            subprocess.run([*argv, "--out", str(out_npz)], stdout=subprocess.DEVNULL,
                           check=True, env=env)

        def peer_process():
            subprocess.run([sys.executable, "-c", _PEER_SCRIPT.format(n=N_SPEEDS)],
                           check=True, env=env)

        def peer_loop():
            return model.calc_eigen(v=speeds)[0]

        (t_json, t_npz, t_peer_process, t_peer), (_, _, _, theirs) = interleaved_medians(
            [cli_json, cli_npz, peer_process, peer_loop], REPEATS)
        doc = json.loads(out_json.read_text())
        size = out_json.stat().st_size
    ours = np.array(doc["eigenvalues"])[..., 0] + 1j * np.array(doc["eigenvalues"])[..., 1]
    idx = slice(None, None, 97)
    err = max(np.max(np.abs(np.sort_complex(a) - np.sort_complex(b)))
              for a, b in zip(ours[idx], theirs[idx], strict=True))
    load = os.getloadavg()
    print(f"velosim eig, benchmark bicycle, {N_SPEEDS:,} speeds, median of {REPEATS} "
          f"(load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, {os.cpu_count()} CPUs):")
    print(f"  velosim, whole process, --json ({size / 1e6:.1f} MB)   {t_json:7.3f} s")
    print(f"  velosim, whole process, --out sweep.npz        {t_npz:7.3f} s")
    print(f"  BicycleParameters, whole process (calc_eigen)  {t_peer_process:7.3f} s")
    print(f"  BicycleParameters, calc_eigen loop only        {t_peer:7.3f} s")
    print(f"  whole process against whole process: --json {t_peer_process / t_json:5.1f}x, "
          f"--out .npz {t_peer_process / t_npz:5.1f}x faster (target >= 5x)")
    print(f"  whole process against BicycleParameters' loop alone: --json "
          f"{t_peer / t_json:5.1f}x, --out .npz {t_peer / t_npz:5.1f}x faster")
    print(f"  max |difference| of the eigenvalues {err:.1e}")


if __name__ == "__main__":
    main()

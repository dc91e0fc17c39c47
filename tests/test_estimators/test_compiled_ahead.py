"""The estimators' kernels are compiled when an estimator is made, not at their first use: in
the real-time engine the first use of a moving axis's reset is the first rig packet, and a
compile there stalls the loop for seconds with a cold Numba cache (it did: the closed-loop
test's roller ran 4 cm/s off the bicycle in a fresh CI checkout)."""

import subprocess
import sys


def test_both_reset_kernels_are_ready_once_an_estimator_exists():
    # a fresh process: what another test compiled earlier must not hide a lazy kernel
    code = (
        "from velosim.estimators.axis import AxisEstimator, axis_reset, axis_reset_moving\n"
        "assert not axis_reset_moving.signatures\n"
        "AxisEstimator(0.5, 1e-3, 25.0, 1.0, 1.0, 60.0, 0.0)\n"
        "print(len(axis_reset.signatures), len(axis_reset_moving.signatures))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["1", "1"]

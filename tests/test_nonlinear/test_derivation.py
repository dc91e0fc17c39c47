"""The generated equations (velosim/nonlinear/equations.py) against their derivation.

Slow: a fresh SymPy derivation (scripts/derive_nonlinear.py, Kane's method) writes exactly the
shipped file. Default run: invariants between generated outputs that come from different
routes through the derivation (energy from the bodies' velocities vs Kane's mass matrix; the
gravity forcing vs the potential energy; the contact height vs its gradient).
"""

import cmath
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from velosim.nonlinear import equations as eq

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "derive_nonlinear.py"
SHIPPED = ROOT / "src" / "velosim" / "nonlinear" / "equations.py"

RNG = np.random.default_rng(11)
STATES = [RNG.uniform([-0.8, -0.1, -1.0], [0.8, 0.1, 1.0]) for _ in range(5)]


def _trig(roll, pitch, steer, sin=np.sin, cos=np.cos):
    return (sin(roll), cos(roll), sin(pitch), cos(pitch), sin(steer), cos(steer))


def _mass(terms):
    m = np.zeros((6, 6))
    m[np.triu_indices(6)] = terms[:21]
    return m + np.triu(m, 1).T


@pytest.mark.parametrize("angles", STATES)
def test_kinetic_energy_equals_half_u_m_u(model, angles):
    speeds = RNG.normal(size=6) * [1.0, 1.0, 5.0, 1.0, 0.1, 15.0]
    terms = eq.dynamics_terms(*_trig(*angles), *speeds, 9.81, 0.0, 0.0, 0.0, model.k)
    m = _mass(terms)
    kinetic, _ = eq.energy(*_trig(*angles), *speeds, 9.81, model.k)
    assert kinetic == pytest.approx(0.5 * speeds @ m @ speeds, rel=1e-13)
    assert np.all(np.linalg.eigvalsh(m) > 0)


@pytest.mark.parametrize("angles", STATES)
def test_gravity_forcing_is_minus_the_gradient_of_the_potential(model, angles):
    # at rest Kane's forcing is the generalised gravity force; u1, u2, u5 are the rates of
    # roll, steer and pitch, so F = -dV/d(roll, steer, pitch) there and 0 for v, yaw, spin
    forcing = np.array(eq.dynamics_terms(*_trig(*angles), *np.zeros(6), 9.81, 0.0, 0.0, 0.0,
                                         model.k)[21:27])
    h = 1e-30
    grad = []
    for j in range(3):
        z = [complex(a) for a in angles]
        z[j] += 1j * h
        potential = eq.energy.py_func(*_trig(*z, sin=cmath.sin, cos=cmath.cos),
                                      *np.zeros(6), 9.81, model.k)[1]
        grad.append(potential.imag / h)
    d_roll, d_pitch, d_steer = grad
    np.testing.assert_allclose(forcing[[0, 1, 4]], [-d_roll, -d_steer, -d_pitch],
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(forcing[[2, 3, 5]], 0.0, atol=1e-12)


@pytest.mark.parametrize("angles", STATES)
def test_contact_height_gradient(model, angles):
    f = eq.contact_height(*_trig(*angles), model.k)
    h = 1e-30
    for j, index in ((0, 1), (1, 2), (2, 3)):   # roll, pitch, steer
        z = [complex(a) for a in angles]
        z[j] += 1j * h
        value = eq.contact_height.py_func(*_trig(*z, sin=cmath.sin, cos=cmath.cos), model.k)[0]
        assert f[index] == pytest.approx(value.imag / h, rel=1e-12, abs=1e-14)


def test_loads_enter_as_generalised_forces(model):
    base = np.array(eq.dynamics_terms(*_trig(0.3, 0.01, 0.2), *np.ones(6), 9.81, 0.0, 0.0, 0.0,
                                      model.k)[21:27])
    for j in range(3):
        loads = [0.0, 0.0, 0.0]
        loads[j] = 1.0
        with_load = np.array(eq.dynamics_terms(*_trig(0.3, 0.01, 0.2), *np.ones(6), 9.81,
                                               *loads, model.k)[21:27])
        unit = np.zeros(6)
        unit[j] = 1.0     # T_roll on roll, T_steer on steer, F_long on the speed
        np.testing.assert_allclose(with_load - base, unit, atol=1e-13)


def test_reduced_system_is_t_transpose_m_t():
    m = RNG.normal(size=(6, 6))
    m = m @ m.T
    f = RNG.normal(size=6)
    a = RNG.normal(size=(3, 3))
    a[1, 2] = 0.0           # the pitch rate does not depend on the speed
    b = RNG.normal(size=3)
    t = np.vstack([np.eye(3), a])
    want_r = t.T @ m @ t
    want_y = t.T @ (f - m @ np.concatenate([np.zeros(3), b]))
    got = eq.reduced_system(*m[np.triu_indices(6)], *f, *a[0], a[1, 0], a[1, 1], *a[2], *b)
    np.testing.assert_allclose(got[:6], want_r[np.triu_indices(3)], rtol=1e-13)
    np.testing.assert_allclose(got[6:], want_y, rtol=1e-13, atol=1e-13)



def _kane_route(angles, speeds, inputs, k):
    """The constrained equations the long way, for :func:`constrained_equations` to equal:
    KanesMethod's M, F and contact bias c (``dynamics_terms``), the constraint rows B
    (``contact_rows`` and the gradient of f) solved for the dependent speeds by NumPy
    (u_d = A u_i, u_d' = A u_i' + b from B u' + c = 0) and T^T M T, T^T (F - M [0; b])."""
    trig = _trig(*angles)
    _, f_roll, f_pitch, f_steer = eq.contact_height(*trig, k)
    rows = eq.contact_rows(*trig, k)
    # speeds (roll rate, steer rate, speed, yaw rate, pitch rate, front spin)
    b_rows = np.array([rows[:6], [*rows[6:11], 0.0],
                       [f_roll, f_steer, 0.0, 0.0, f_pitch, 0.0]])
    a = -np.linalg.solve(b_rows[:, 3:], b_rows[:, :3])
    u = np.concatenate([speeds, a @ speeds])
    terms = np.array(eq.dynamics_terms(*trig, *u, *inputs, k))
    m, f, c = _mass(terms), terms[21:27], terms[27:30]
    bias = -np.linalg.solve(b_rows[:, 3:], c)
    t = np.vstack([np.eye(3), a])
    r = t.T @ m @ t
    y = t.T @ (f - m @ np.concatenate([np.zeros(3), bias]))
    return r[np.triu_indices(3)], y, u[3:], a, bias


@pytest.mark.parametrize("angles", STATES)
def test_constrained_equations_equal_kanes_method(model, angles):
    # the per-step kernel's forcing and contact bias come from recursive kinematics (the
    # script's recursive_terms), KanesMethod's from differentiated velocities: two routes
    speeds = RNG.normal(size=3) * [1.0, 1.0, 5.0]
    inputs = (9.81 * RNG.uniform(0.9, 1.0), *RNG.normal(size=3) * [5.0, 2.0, 20.0])
    got = eq.constrained_equations(*_trig(*angles), *speeds, *inputs, model.k)
    r, y, dependent, a, bias = _kane_route(angles, speeds, inputs, model.k)
    np.testing.assert_allclose(got[:6], r, rtol=1e-13, atol=1e-13 * np.abs(r).max())
    np.testing.assert_allclose(got[6:9], y, rtol=1e-12, atol=1e-13 * np.abs(y).max())
    np.testing.assert_allclose(got[9:12], dependent, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(got[12:20], np.delete(a.ravel(), 5), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(got[20:23], bias, rtol=1e-12, atol=1e-13 * np.abs(bias).max())
    assert abs(a[1, 2]) < 1e-15                   # the pitch rate does not depend on the speed
    assert np.abs(y).max() > 1.0 and np.abs(bias).max() > 0.1     # not a comparison of zeros


@pytest.fixture(scope="module")
def derivation():
    spec = importlib.util.spec_from_file_location("derive_nonlinear", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_fresh_derivation_equals_the_shipped_code(derivation):
    assert derivation.generate_source() == SHIPPED.read_text()


@pytest.mark.slow
def test_derivation_checks(derivation):
    import sympy as sp

    d = derivation.derive()
    # the rear wheel's material contact point is at rest with the chosen speeds
    frames, points = d["frames"], d["points"]
    rear = points["Ro"].vel(frames["N"]) + frames["R"].ang_vel_in(frames["N"]).cross(
        d["symbols"]["rR"] * frames["B0"].z)
    assert all(sp.simplify(rear.dot(axis)) == 0 for axis in (frames["N"].x, frames["N"].y,
                                                               frames["N"].z))
    # numerically: no front-spin term across the wheel's track; the normal row is grad f
    rt = derivation._runtime_symbols(d)
    values = dict(zip(d["q"][1:4], (0.3, 0.02, -0.4), strict=True))
    values.update({s: v for s, v in zip(d["u"], (0.1, -0.2, 4.0, 0.3, 0.05, -12.0),
                                        strict=True)})
    params = {d["symbols"][n]: v for n, v in zip(derivation.PARAMETER_NAMES,
                                                  [1.02, 0.08, np.pi / 10, 0.3, 2.0, 0.0603,
                                                   0.12, 0.3, -0.9, 85.0, 9.2, 11.0, 2.8, 2.4,
                                                   0.9, -0.7, 4.0, 0.05892, 0.06, 0.00708,
                                                   -0.00756, 0.35, 3.0, 0.1405, 0.28],
                                                  strict=True)}
    del rt

    def num(expr):
        return float(expr.subs(params).subs(values).evalf())

    assert abs(num(d["row_lateral_spin"])) < 1e-14
    _, f_roll, f_pitch, f_steer = d["contact"]
    normal = num(d["row_normal"])
    u1, u2, _, _, u5, _ = d["u"]
    want = num(f_roll * u1 + f_pitch * u5 + f_steer * u2)
    assert normal == pytest.approx(want, rel=1e-12)

"""Symbolic derivation of the nonlinear Whipple-Carvallo bicycle (Kane's method) with SymPy.

It writes ``src/velosim/nonlinear/equations.py``, the generated, compiled (Numba) equations the
package runs; no SymPy at run time. ``python scripts/derive_nonlinear.py`` regenerates the file,
``--check`` exits 1 if the shipped file differs from a fresh derivation (the slow test
tests/test_nonlinear/test_derivation.py does the same).

The model (Basu-Mandal, Chatterjee & Papadopoulos 2007; Moore 2012, ch. 2) on the Meijaard
et al. 2007 parameter set: rear wheel R, rear frame with rider B, front frame H, front wheel F,
two knife-edge wheels rolling without slip on the road plane. Axes as Meijaard 2007: x forward,
y right, z down (normal to the road).

Frames: A = yaw psi about the road normal; B0 = roll phi about A.x (the rear wheel's plane);
C = pitch theta about B0.y (the rear frame; theta = 0 in the reference configuration of the
benchmark); D = C turned by the steer axis tilt lam about C.y (D.z is the steer axis, pointing
down and forward); E = steer delta about D.z (the front frame); F = the front wheel, spinning
about E.y. The rear wheel spins about C.y.

Generalised speeds (Kane's u): u1 = roll rate, u2 = steer rate, u3 = v (the speed of the rear
contact point along A.x), u4 = yaw rate, u5 = pitch rate, u6 = front wheel spin rate relative
to the front frame (about E.y, negative when rolling forward). The rear wheel's rolling
constraint is built into the speeds: the rear contact moves at v A.x and the rear wheel spins
relative to the rear frame at -v/rR - u5 about C.y, so the rear wheel's material contact point
is at rest (checked below). The front wheel's three contact conditions (its material contact
point at rest) are the constraints B(q) u = 0: along the front wheel's heading, across it and
normal to the road; the third is the time derivative of the holonomic constraint, the front
contact on the road, f(phi, theta, delta) = 0.

Kane's equations of the unconstrained six-speed system, M(q) u' = F(q, u), are generated with
B and the velocity-product part c(q, u) of the constraints' time derivative, B u' + c = 0. The
package embeds the constraints numerically (velosim.nonlinear.dynamics): with independent
speeds u_i = (u1, u2, u3) and u_d = A u_i, u_d' = A u_i' + b (A = -B_d^-1 B_i, b = -B_d^-1 c),
the constrained equations are [I A^T] (M u' - F) = 0, which is Kane's method with the
nonholonomic partial velocities. Loads: gravity g_n (the component normal to the road) on the
four mass centres, the roll torque T_roll on the rear frame about A.x (reacted by the ground),
the steer torque T_steer between rear and front frame about the steer axis, and the
longitudinal force F_long along A.x at the rear contact (drive, brakes, rolling resistance, air
drag and the road's grade, as in the linear submodel's eq 18).

Every runtime angle enters through its sine and cosine (arguments ``s_roll, c_roll, ...``);
parameter-only subexpressions are hoisted into ``constants(b)``, evaluated once per bicycle.
"""

from __future__ import annotations

import argparse
import sys
from functools import lru_cache
from pathlib import Path

import sympy as sp
import sympy.physics.mechanics as me
from sympy.printing.pycode import PythonCodePrinter

TARGET = Path(__file__).resolve().parents[1] / "src" / "velosim" / "nonlinear" / "equations.py"

#: The bicycle parameters the equations take (Meijaard 2007 Table 1 without g; g_n is an input).
PARAMETER_NAMES = (
    "w", "c", "lam", "rR", "mR", "IRxx", "IRyy",
    "xB", "zB", "mB", "IBxx", "IByy", "IBzz", "IBxz",
    "xH", "zH", "mH", "IHxx", "IHyy", "IHzz", "IHxz",
    "rF", "mF", "IFxx", "IFyy",
)
ANGLES = ("roll", "pitch", "steer")
SPEEDS = ("roll_rate", "steer_rate", "speed", "yaw_rate", "pitch_rate", "front_spin")
INPUTS = ("g_n", "T_roll", "T_steer", "F_long")


@lru_cache(maxsize=1)
def derive() -> dict[str, object]:
    """Derive the model; returns the SymPy expressions the generated code evaluates.

    Keys: ``"symbols"`` (name -> Symbol), ``"contact"`` [f, f_roll, f_pitch, f_steer],
    ``"rows"`` (the heading and lateral constraint rows, 6 + 5 coefficients), ``"mass"`` (the
    21 upper-triangle entries of M), ``"forcing"`` (6), ``"bias"`` [c_heading, c_lateral,
    c_normal], ``"energy"`` [kinetic, potential], ``"hub_acc"`` (rear hub acceleration, A
    axes) and, for the checks, ``"kane"`` and friends.
    """
    sym = {n: sp.Symbol(n, real=True) for n in PARAMETER_NAMES + INPUTS}
    w, c, lam, rR, rF = (sym[n] for n in ("w", "c", "lam", "rR", "rF"))
    xB, zB, xH, zH = (sym[n] for n in ("xB", "zB", "xH", "zH"))
    mR, mB, mH, mF = (sym[n] for n in ("mR", "mB", "mH", "mF"))
    g_n, T_roll, T_steer, F_long = (sym[n] for n in INPUTS)

    yaw, roll, pitch, steer, dist, spin = me.dynamicsymbols("yaw roll pitch steer dist spin")
    u = me.dynamicsymbols("u1:7")
    u1, u2, u3, u4, u5, u6 = u
    q = [yaw, roll, pitch, steer, dist, spin]
    kd_eqs = [yaw.diff() - u4, roll.diff() - u1, pitch.diff() - u5, steer.diff() - u2,
              dist.diff() - u3, spin.diff() - u6]
    qdot_to_u = {yaw.diff(): u4, roll.diff(): u1, pitch.diff(): u5, steer.diff(): u2,
                 dist.diff(): u3, spin.diff(): u6}

    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (yaw, N.z))
    B0 = A.orientnew("B0", "Axis", (roll, A.x))
    C = B0.orientnew("C", "Axis", (pitch, B0.y))
    D = C.orientnew("D", "Axis", (lam, C.y))
    E = D.orientnew("E", "Axis", (steer, D.z))
    F = E.orientnew("F", "Axis", (spin, E.y))
    R = me.ReferenceFrame("R")
    A.set_ang_vel(N, u4 * N.z)
    B0.set_ang_vel(A, u1 * A.x)
    C.set_ang_vel(B0, u5 * B0.y)
    E.set_ang_vel(D, u2 * D.z)
    F.set_ang_vel(E, u6 * E.y)
    R.set_ang_vel(C, (-u3 / rR - u5) * C.y)   # the rear wheel rolls: its contact is at rest

    # points: rear contact PR on the road, rear hub, rear frame mass centre, the steer axis'
    # point S0 on the road in the reference configuration, front frame mass centre, front hub
    O = me.Point("O")
    O.set_vel(N, 0)
    PR = O.locatenew("PR", 0)
    PR.set_vel(N, u3 * A.x)
    Ro = PR.locatenew("Ro", -rR * B0.z)
    Ro.v2pt_theory(PR, N, B0)
    Bo = Ro.locatenew("Bo", xB * C.x + (zB + rR) * C.z)
    Bo.v2pt_theory(Ro, N, C)
    S0 = Ro.locatenew("S0", (w + c) * C.x + rR * C.z)
    S0.v2pt_theory(Ro, N, C)

    def in_steer_axes(x, z):
        """Offset from S0 given in C axes at zero steer -> its components in the E axes."""
        vec = x * C.x + z * C.z
        return vec.dot(D.x), vec.dot(D.z)

    hx, hz = in_steer_axes(xH - w - c, zH)
    Ho = S0.locatenew("Ho", hx * E.x + hz * E.z)
    Ho.v2pt_theory(S0, N, E)
    fx, fz = in_steer_axes(-c, -rF)
    Fo = S0.locatenew("Fo", fx * E.x + fz * E.z)
    Fo.v2pt_theory(S0, N, E)
    # front contact: the wheel's lowest point, rF from the hub along the wheel plane's steepest
    # descent d = (z - (z.a) a) / |z - (z.a) a|, a = E.y the axle, z = A.z the road normal
    nz = A.z.dot(E.y)
    root = sp.sqrt(1 - nz**2)
    PF = Fo.locatenew("PF", rF * (A.z - nz * E.y) / root)
    PF.v2pt_theory(Fo, N, F)       # the front wheel's material point at the contact

    # front frame inertia about its mass centre in the E axes (Meijaard's is in C axes)
    IH_C = sp.Matrix([[sym["IHxx"], 0, sym["IHxz"]], [0, sym["IHyy"], 0],
                      [sym["IHxz"], 0, sym["IHzz"]]])
    rot = D.dcm(C)                  # rows: D axes in C components
    IH_D = rot * IH_C * rot.T
    bodies = [
        me.RigidBody("rear_wheel", Ro, R, mR,
                     (me.inertia(C, sym["IRxx"], sym["IRyy"], sym["IRxx"]), Ro)),
        me.RigidBody("rear_frame", Bo, C, mB,
                     (me.inertia(C, sym["IBxx"], sym["IByy"], sym["IBzz"], 0, 0, sym["IBxz"]),
                      Bo)),
        me.RigidBody("front_frame", Ho, E, mH,
                     (me.inertia(E, IH_D[0, 0], IH_D[1, 1], IH_D[2, 2], IH_D[0, 1], IH_D[1, 2],
                                 IH_D[0, 2]), Ho)),
        me.RigidBody("front_wheel", Fo, F, mF,
                     (me.inertia(E, sym["IFxx"], sym["IFyy"], sym["IFxx"]), Fo)),
    ]
    down_c, down_e = A.z.express(C), A.z.express(E)   # the road normal in body axes
    loads = [(Ro, mR * g_n * down_c), (Bo, mB * g_n * down_c), (Ho, mH * g_n * down_e),
             (Fo, mF * g_n * down_e),
             (C, T_roll * A.x - T_steer * D.z), (E, T_steer * D.z),
             (PR, F_long * A.x)]
    # each body's velocities in its own axes (C for the rear wheel and frame, E for the front
    # ones): Kane's dot products then pair components of one frame, far fewer operations
    for body in bodies:
        axes = C if body.frame in (C, R) else E
        body.masscenter.set_vel(N, body.masscenter.vel(N).express(axes))
        body.frame.set_ang_vel(N, body.frame.ang_vel_in(N).express(axes))
    kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd_eqs)
    kane.kanes_equations(bodies, loads)
    mass = kane.mass_matrix
    forcing = kane.forcing

    # constraints: the front wheel's material contact point at rest
    v_pf = PF.vel(N)
    heading = E.y.cross(A.z)        # along the front wheel's track (unnormalised)
    lateral = A.z.cross(heading)    # across it, in the road plane
    # the holonomic constraint: the front contact on the road; d . A.z = root exactly
    f = Fo.pos_from(PR).dot(A.z) + rF * root
    row_h = v_pf.dot(heading)
    row_l = v_pf.dot(lateral)
    acc_pf = v_pf.dt(N).subs(qdot_to_u)
    no_udot = {ui.diff(): 0 for ui in u}
    bias_h = acc_pf.dot(heading).subs(no_udot)
    bias_l = acc_pf.dot(lateral).subs(no_udot)
    angles_q = (roll, pitch, steer)
    grad = [f.diff(a) for a in angles_q]
    rates = (u1, u5, u2)
    # c_normal = d2f/dt2 at u' = 0: the Hessian of f on the angle rates
    bias_n = sum(f.diff(a).diff(b) * ra * rb for a, ra in zip(angles_q, rates, strict=True)
                 for b, rb in zip(angles_q, rates, strict=True))

    kinetic = sum(sp.Rational(1, 2) * b.mass * b.masscenter.vel(N).dot(b.masscenter.vel(N))
                  + sp.Rational(1, 2) * b.frame.ang_vel_in(N).dot(
                      b.central_inertia.dot(b.frame.ang_vel_in(N))) for b in bodies)
    potential = -g_n * sum(b.mass * b.masscenter.pos_from(PR).dot(A.z) for b in bodies)
    # the rear hub's velocity written afresh in A and B0 (Ro.vel is in C axes, with the pitch)
    hub_vel = u3 * A.x + (u4 * A.z + u1 * A.x).cross(-rR * B0.z)
    hub_acc = hub_vel.dt(N).subs(qdot_to_u)
    hub_vel = [hub_vel.dot(A.x), hub_vel.dot(A.y), hub_vel.dot(A.z)]
    hub_acc = [hub_acc.dot(A.x), hub_acc.dot(A.y), hub_acc.dot(A.z)]

    return {
        "symbols": sym, "q": q, "u": u, "angles_q": angles_q, "yaw": yaw,
        "frames": {"N": N, "A": A, "B0": B0, "C": C, "D": D, "E": E, "F": F, "R": R},
        "points": {"PR": PR, "Ro": Ro, "Bo": Bo, "S0": S0, "Ho": Ho, "Fo": Fo, "PF": PF},
        "bodies": bodies,
        "kane": kane, "contact": [f, *grad], "row_normal": v_pf.dot(A.z),
        "rows": [row_h.diff(ui) for ui in u] + [row_l.diff(ui) for ui in u[:5]],
        "row_lateral_spin": row_l.diff(u6),
        "mass": [mass[i, j] for i in range(6) for j in range(i, 6)],
        "forcing": list(forcing), "bias": [bias_h, bias_l, bias_n],
        "energy": [kinetic, potential], "hub_vel": hub_vel, "hub_acc": hub_acc,
    }


# --------------------------------------------------------------------------------- code output
def _runtime_symbols(d: dict) -> dict:
    """dynamicsymbol -> plain Symbol; sin/cos of each runtime angle -> s_/c_ symbols."""
    q, u = d["q"], d["u"]
    sub = {}
    for qi, name in zip(d["angles_q"], ANGLES, strict=True):
        sub[sp.sin(qi)] = sp.Symbol(f"s_{name}", real=True)
        sub[sp.cos(qi)] = sp.Symbol(f"c_{name}", real=True)
    speed = {ui: sp.Symbol(n, real=True) for ui, n in zip(u, SPEEDS, strict=True)}
    acc = {ui.diff(): sp.Symbol(n + "_acc", real=True) for ui, n in zip(u, SPEEDS, strict=True)}
    return {"trig": sub, "speeds": speed, "acc": acc, "q": q}


def _to_runtime(expr, rt):
    expr = me.msubs(expr, rt["acc"])
    expr = me.msubs(expr, rt["speeds"])
    expr = expr.subs(rt["trig"])
    left = [s for s in expr.atoms(sp.Function) if s.has(*rt["q"])]
    if left:  # pragma: no cover - guards the derivation
        raise RuntimeError(f"runtime angle left outside sin/cos: {left}")
    return expr


def _materialise(defs: list, rt: dict, name: str, vec, frame):
    """``vec`` in ``frame``'s axes with each component that is not a single term replaced by
    a new symbol ``{name}_x`` (``_y``, ``_z``) whose runtime definition is appended to
    ``defs``: later vectors are built on these names, not on their expansions."""
    out = 0 * frame.x
    for axis, label in zip((frame.x, frame.y, frame.z), "xyz", strict=True):
        c = _to_runtime(sp.sympify(vec.dot(axis)), rt)
        if sp.count_ops(c) < 12:
            c = sp.expand(c)
        if c == 0:
            continue
        coeff, rest = c.as_coeff_Mul()
        if c.is_Symbol or c.is_Number or (rest.is_Symbol and coeff.is_Number):
            out += c * axis
        else:
            symbol = sp.Symbol(f"{name}_{label}", real=True)
            defs.append((symbol, c))
            out += symbol * axis
    return out


@lru_cache(maxsize=1)
def recursive_terms() -> dict[str, list]:
    """Kane's forcing and the constraints' velocity-product terms by recursive kinematics.

    The same model as :func:`derive` (its frames, points, bodies and loads), the same
    generalised forces, written the way they are cheapest to evaluate: the generalised inertia
    forces' velocity-product part F*_r = sum over the bodies of v_r . (-m a) + w_r . (-(I al +
    w x I w)) (Kane & Levinson 1985, ch. 5), with the velocity-product parts of the angular
    accelerations (al_child = al_parent + w_parent x (u_rel axis)) and of the points'
    accelerations (a_P = a_O + al x r_OP + w x (w x r_OP), r_OP fixed in the body) passed down
    the chain yaw, roll, pitch, steer, spin from the rear contact, each vector named (its
    components in its body's axes) instead of expanded. Gravity joins the inertia force,
    m (g_n A.z - a). The front wheel's material contact point: a = a_Fo + al_F x r + w_F x r'
    with r = rF d, d = (A.z - n E.y)/sqrt(1 - n^2), n = A.z . E.y, A.z fixed in N and
    E.y' = w_E x E.y; its components along the heading, across it and along A.z are the
    velocity-product terms c of the three contact rows (A.z: the normal row is the gradient
    of f, so this is the Hessian form of :func:`derive`'s c_normal).

    Returns ``{"defs": [(symbol, runtime expression), ...] in order of definition, "forcing":
    [6], "bias": [c_heading, c_lateral, c_normal]}``; tests/test_nonlinear/test_derivation.py
    checks them against KanesMethod's forcing and :func:`derive`'s bias.
    """
    d = derive()
    rt = _runtime_symbols(d)
    fr, pt, sym = d["frames"], d["points"], d["symbols"]
    A, B0, C, D, E = (fr[n] for n in ("A", "B0", "C", "D", "E"))
    u1, u2, u3, u4, u5, u6 = d["u"]
    rR, rF, g_n = sym["rR"], sym["rF"], sym["g_n"]
    defs: list = []

    def named(name, vec, frame):
        return _materialise(defs, rt, name, vec, frame)

    def express(vec, frame):
        return vec.express(frame) if vec != 0 else 0 * frame.x

    # angular velocities (each in its frame's axes) and their velocity-product derivatives
    w_B0 = named("w_B0", u4 * A.z + u1 * A.x, B0)
    w_C = named("w_C", w_B0 + u5 * B0.y, C)
    w_E = named("w_E", w_C + u2 * D.z, E)
    w_F = w_E + u6 * E.y
    spin_rel = -u3 / rR - u5                 # the rear wheel relative to the rear frame
    w_R = w_C + spin_rel * C.y
    al_B0 = named("al_B0", (u4 * A.z).cross(u1 * A.x), B0)
    al_C = named("al_C", al_B0 + w_B0.cross(u5 * B0.y), C)
    al_E = named("al_E", al_C + w_C.cross(u2 * D.z), E)
    al_F = named("al_F", al_E + w_E.cross(u6 * E.y), E)
    al_R = named("al_R", al_C + w_C.cross(spin_rel * C.y), C)

    def carried(name, a_from, al, w, r, frame):
        """a_P = a_O + al x r + w x (w x r) for r = P - O fixed in the frame of w."""
        r, al, w = r.express(frame), express(al, frame), express(w, frame)
        return named(name, express(a_from, frame) + al.cross(r) + w.cross(w.cross(r)), frame)

    PR, Ro, Bo, S0, Ho, Fo = (pt[n] for n in ("PR", "Ro", "Bo", "S0", "Ho", "Fo"))
    a_PR = u3 * u4 * A.y                     # d/dt (v A.x) at v' = 0
    a_Ro = carried("a_Ro", a_PR, al_B0, w_B0, Ro.pos_from(PR), B0)
    a_Bo = carried("a_Bo", a_Ro, al_C, w_C, Bo.pos_from(Ro), C)
    a_S0 = carried("a_S0", a_Ro, al_C, w_C, S0.pos_from(Ro), C)
    a_Ho = carried("a_Ho", a_S0, al_E, w_E, Ho.pos_from(S0), E)
    a_Fo = carried("a_Fo", a_S0, al_E, w_E, Fo.pos_from(S0), E)

    # the front wheel's contact point
    z_E = named("z_E", A.z, E)
    n = z_E.dot(E.y)
    root = sp.Symbol("root_E", real=True)
    defs.append((root, sp.sqrt(1 - _to_runtime(n, rt) ** 2)))
    d_E = named("d_E", (z_E - n * E.y) / root, E)
    ey_rate = w_E.cross(E.y)
    n_rate = sp.Symbol("n_rate", real=True)
    defs.append((n_rate, _to_runtime(z_E.dot(ey_rate), rt)))
    d_rate = named("d_rate", (-n_rate * E.y - n * ey_rate) / root + d_E * (n * n_rate / root**2),
                   E)
    a_PF = named("a_PF", a_Fo + al_F.cross(rF * d_E) + w_F.cross(rF * d_rate), E)
    heading = E.y.cross(A.z)
    bias = [_to_runtime(a_PF.dot(axis), rt) for axis in (heading, A.z.cross(heading), A.z)]

    # generalised forces: gravity and inertia through each body's partial velocities
    z_C = named("z_C", A.z, C)
    motion = {"rear_wheel": (a_Ro, C, w_R, al_R, C), "rear_frame": (a_Bo, C, w_C, al_C, C),
              "front_frame": (a_Ho, E, w_E, al_E, E), "front_wheel": (a_Fo, E, w_F, al_F, E)}
    forcing = [sp.Integer(0)] * 6
    N = fr["N"]
    for body in d["bodies"]:
        a, axes, w, al, w_axes = motion[body.name]
        tag = "".join(word[0] for word in body.name.split("_"))     # rw, rf, ff, fw
        z = z_C if axes == C else z_E
        force = named(f"G_{tag}", body.mass * (g_n * z - express(a, axes)), axes)
        inertia = body.central_inertia
        w, al = express(w, w_axes), express(al, w_axes)
        torque = named(f"H_{tag}", -((inertia & al) + w.cross(inertia & w)), w_axes)
        vel, omega = body.masscenter.vel(N), body.frame.ang_vel_in(N)
        for r, ur in enumerate(d["u"]):
            v_r = me.partial_velocity([vel], [ur], N)[0][0]
            w_r = me.partial_velocity([omega], [ur], N)[0][0]
            forcing[r] += _to_runtime(express(v_r, axes).dot(force)
                                      + express(w_r, w_axes).dot(torque), rt)
    # the other loads (torques, the longitudinal force): Kane's forcing at rest without gravity
    rest = {ui: 0 for ui in d["u"]}
    loads = [_to_runtime(me.msubs(e, rest).subs(g_n, 0), rt) for e in d["forcing"]]
    forcing = [f + load for f, load in zip(forcing, loads, strict=True)]
    return {"defs": defs, "forcing": forcing, "bias": bias}


class _Printer(PythonCodePrinter):
    """Plain arithmetic; sqrt as np.sqrt (Numba compiles it for float64 and complex128, the
    complex-step linearisation); integer powers as products."""

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 1 < exp <= 4:
            b = self.parenthesize(base, 100)
            return "*".join([b] * int(exp))
        if exp == sp.Rational(1, 2):
            return f"np.sqrt({self._print(base)})"
        if exp == -sp.Rational(1, 2):
            return f"(1.0/np.sqrt({self._print(base)}))"
        if exp.is_Integer and -4 <= exp < 0:
            b = self.parenthesize(base, 100)
            return "(1.0/(" + "*".join([b] * int(-exp)) + "))"
        if exp == sp.Rational(3, 2):
            return f"({self._print(base)})*np.sqrt({self._print(base)})"
        if exp == -sp.Rational(3, 2):
            b = self._print(base)
            return f"(1.0/(({b})*np.sqrt({b})))"
        return super()._print_Pow(expr, rational)

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Rational(self, expr):
        # the double nearest p/q, as p.0/q.0 evaluates (IEEE division is correctly rounded)
        return repr(float(expr.p) / float(expr.q))

    def _print_Integer(self, expr):
        return f"{float(expr)!r}"

    def _print_sin(self, expr):
        return f"np.sin({self._print(expr.args[0])})"

    def _print_cos(self, expr):
        return f"np.cos({self._print(expr.args[0])})"


_FUNCTIONS = {
    # name: (argument names, output names, doc)
    "contact_height": (
        [f"{t}_{a}" for a in ANGLES for t in ("s", "c")],
        ["f", "f_roll", "f_pitch", "f_steer"],
        "Depth f of the front wheel's lowest point below the road (its component along the\n"
        "    road normal A.z, down, from the rear contact): the holonomic constraint is f = 0.\n"
        "    Also its partial derivatives by roll, pitch and steer."),
    "contact_rows": (
        [f"{t}_{a}" for a in ANGLES for t in ("s", "c")],
        [f"Bh_{n}" for n in SPEEDS] + [f"Bl_{n}" for n in SPEEDS[:5]],
        "Coefficients of the front wheel's contact velocity along its heading (Bh_*, the heading\n"
        "    E.y x A.z, unnormalised) and across it (Bl_*, A.z x heading) in the six speeds; the\n"
        "    lateral row has no front-spin term. The normal row is the gradient of f."),
    "dynamics_terms": (
        [f"{t}_{a}" for a in ANGLES for t in ("s", "c")] + list(SPEEDS) + list(INPUTS),
        [f"M{i}{j}" for i in range(6) for j in range(i, 6)] + [f"F{i}" for i in range(6)]
        + ["c_heading", "c_lateral", "c_normal"],
        "Kane's equations of the six-speed system, M u' = F (M: upper triangle, row-major), and\n"
        "    the velocity-product parts c of the three contact rows' time derivatives,\n"
        "    B u' + c = 0 (heading, lateral, normal)."),
    "energy": (
        [f"{t}_{a}" for a in ANGLES for t in ("s", "c")] + list(SPEEDS) + ["g_n"],
        ["kinetic", "potential"],
        "Kinetic energy (from the bodies' velocities, not from M) and potential energy -g_n sum\n"
        "    m z (J; z down from the rear contact's road plane)."),
    "rear_hub_velocity": (
        ["s_roll", "c_roll", "roll_rate", "speed", "yaw_rate"],
        ["vx", "vy", "vz"],
        "Velocity of the rear hub in the A (heading) axes."),
    "rear_hub_acceleration": (
        ["s_roll", "c_roll", "roll_rate", "speed", "yaw_rate", "roll_rate_acc", "speed_acc",
         "yaw_rate_acc"],
        ["ax", "ay", "az"],
        "Acceleration of the rear hub in the A (heading) axes."),
}


def _function_outputs(d: dict, rt: dict) -> dict[str, list]:
    convert = [_to_runtime(e, rt) for e in (
        d["contact"] + d["rows"] + d["mass"] + d["forcing"] + d["bias"] + d["energy"]
        + d["hub_vel"] + d["hub_acc"])]
    n = [4, 11, 21 + 6 + 3, 2, 3, 3]
    out, k = {}, 0
    for name, size in zip(_FUNCTIONS, n, strict=True):
        out[name] = convert[k:k + size]
        k += size
    return out


def _reduced_lines(printer, mass: str, force: str, zero=frozenset()) -> tuple[list, list]:
    """Kane's reduced equations T^T M T u_i' = T^T (F - M [0; b]) in unrolled scalar code.

    T = [I; A] with the embedding's rows (a4*: yaw rate, a5*: pitch rate, a53 = 0,
    a6*: front spin); three stages (P = M T, then T^T P, and the right-hand side) so that no
    product is formed twice. ``mass`` and ``force`` name the entries ("m{i}{j}", "f{i}"),
    ``zero`` the mass entries (i, j) known to vanish. Returns (lines, output names).
    """
    m = [[None] * 6 for _ in range(6)]
    for i in range(6):
        for j in range(i, 6):
            m[i][j] = m[j][i] = (sp.Integer(0) if (i, j) in zero
                                 else sp.Symbol(mass.format(i=i, j=j)))
    f = [sp.Symbol(force.format(i=i)) for i in range(6)]
    a = {(d, j): sp.Symbol(f"a{d + 1}{j + 1}") for d in (3, 4, 5) for j in range(3)}
    a[(4, 2)] = sp.Integer(0)     # the pitch rate does not depend on the speed
    t = [[sp.Integer(1 if i == j else 0) for j in range(3)] for i in range(3)]
    t += [[a[(d, j)] for j in range(3)] for d in (3, 4, 5)]
    b = [0, 0, 0, sp.Symbol("b4"), sp.Symbol("b5"), sp.Symbol("b6")]
    lines = []
    pmat = [[sp.Symbol(f"p{i}{j}") for j in range(3)] for i in range(6)]
    r_exprs = {(i, j): sum(t[q][i] * pmat[q][j] for q in range(6))
               for i in range(3) for j in range(i, 3)}
    used = set().union(*(e.free_symbols for e in r_exprs.values()))
    for i in range(6):
        for j in range(3):
            if pmat[i][j] in used:
                expr = sum(m[i][q] * t[q][j] for q in range(6))
                lines.append(f"    {pmat[i][j]} = {printer.doprint(expr)}")
    outs = []
    for (i, j), expr in r_exprs.items():
        lines.append(f"    r{i}{j} = {printer.doprint(expr)}")
        outs.append(f"r{i}{j}")
    for i in range(6):
        expr = f[i] - sum(m[i][d] * b[d] for d in (3, 4, 5))
        lines.append(f"    g{i} = {printer.doprint(expr)}")
    g = [sp.Symbol(f"g{i}") for i in range(6)]
    for j in range(3):
        expr = sum(t[q][j] * g[q] for q in range(6))
        lines.append(f"    y{j} = {printer.doprint(expr)}")
        outs.append(f"y{j}")
    return lines, outs


def _reduced_system_source(printer) -> list[str]:
    """``reduced_system``: :func:`_reduced_lines` on its 38 arguments."""
    args = ([f"m{i}{j}" for i in range(6) for j in range(i, 6)] + [f"f{i}" for i in range(6)]
            + ["a41", "a42", "a43", "a51", "a52", "a61", "a62", "a63", "b4", "b5", "b6"])
    body, outs = _reduced_lines(printer, "m{i}{j}", "f{i}")
    doc = _reduced_lines.__doc__.split("``mass``")[0].strip()
    return ["@njit(**_JIT)",
            f"def reduced_system({', '.join(args)}):",
            f'    """{doc}',
            "",
            "    Returns (r00, r01, r02, r11, r12, r22, y0, y1, y2): the reduced mass",
            "    matrix' upper triangle and right-hand side.",
            '    """',
            *body,
            f"    return ({', '.join(outs)},)\n\n"]


#: The embedding u_d = A u_i from the gradient of f (normal row) and the contact rows: in the
#: order normal, lateral, heading the rows are triangular in the dependent speeds (pitch rate;
#: yaw rate; front spin), so A is three reciprocals and products, no matrix solve.
_EMBEDDING = """\
    # the embedding u_d = A u_i: the normal row gives the pitch rate, the lateral row the yaw
    # rate, the heading row the front spin (triangular: three reciprocals, no solve)
    inv_n = 1.0/f_pitch
    a51 = -f_roll*inv_n
    a52 = -f_steer*inv_n
    inv_l = -1.0/Bl_yaw_rate
    a41 = (Bl_roll_rate + Bl_pitch_rate*a51)*inv_l
    a42 = (Bl_steer_rate + Bl_pitch_rate*a52)*inv_l
    a43 = Bl_speed*inv_l
    inv_h = -1.0/Bh_front_spin
    a61 = (Bh_roll_rate + Bh_yaw_rate*a41 + Bh_pitch_rate*a51)*inv_h
    a62 = (Bh_steer_rate + Bh_yaw_rate*a42 + Bh_pitch_rate*a52)*inv_h
    a63 = (Bh_speed + Bh_yaw_rate*a43)*inv_h""".splitlines()

_DEPENDENT_SPEEDS = """\
    yaw_rate = a41*roll_rate + a42*steer_rate + a43*speed
    pitch_rate = a51*roll_rate + a52*steer_rate
    front_spin = a61*roll_rate + a62*steer_rate + a63*speed""".splitlines()

#: The constraints' accelerations u_d' = A u_i' + b, triangular like the speeds.
_BIAS = """\
    # the constraints' accelerations u_d' = A u_i' + b (B u' + c = 0), triangular likewise
    b5 = -c_normal*inv_n
    b4 = (c_lateral + Bl_pitch_rate*b5)*inv_l
    b6 = (c_heading + Bh_yaw_rate*b4 + Bh_pitch_rate*b5)*inv_h""".splitlines()

_EMBEDDING_OUTPUTS = ["a41", "a42", "a43", "a51", "a52", "a61", "a62", "a63"]

_COMPOSED = {
    # name: (argument names, parts, doc, outputs); a part is a function of _FUNCTIONS (the
    # indices of its outputs used) or a block of lines of its own
    "embedding": (
        [f"{t}_{a}" for a in ANGLES for t in ("s", "c")],
        [("contact_height", (1, 2, 3)), ("contact_rows", None), _EMBEDDING],
        "The embedding of the velocity constraints, u_d = A u_i: yaw rate\n"
        "    u4 = a41 u1 + a42 u2 + a43 u3, pitch rate u5 = a51 u1 + a52 u2, front spin\n"
        "    u6 = a61 u1 + a62 u2 + a63 u3 (u1, u2, u3: roll rate, steer rate, speed).",
        _EMBEDDING_OUTPUTS),
    "constrained_equations": (
        [f"{t}_{a}" for a in ANGLES for t in ("s", "c")] + list(SPEEDS[:3]) + list(INPUTS),
        [("contact_height", (1, 2, 3)), ("contact_rows", None), _EMBEDDING, _DEPENDENT_SPEEDS,
         ("mass", None), ("recursive", None), _BIAS, "reduced"],
        "The constrained equations at one state in one pass (the per-step kernel): the\n"
        "    embedding (as ``embedding``), the dependent speeds, Kane's mass matrix (as\n"
        "    ``dynamics_terms``), the forcing and the constraints' velocity-product terms by\n"
        "    recursive kinematics (the script's ``recursive_terms``: the same values as\n"
        "    ``dynamics_terms``' in fewer operations), the constraints' accelerations\n"
        "    u_d' = A u_i' + b and the reduced equations (as ``reduced_system``): R u_i' = y,\n"
        "    R = T^T M T (upper triangle), y = T^T (F - M [0; b]).",
        ["r00", "r01", "r02", "r11", "r12", "r22", "y0", "y1", "y2", "yaw_rate", "pitch_rate",
         "front_spin", *_EMBEDDING_OUTPUTS, "b4", "b5", "b6"]),
}


def generate_source() -> str:
    """The text of ``velosim/nonlinear/equations.py`` from a fresh derivation."""
    d = derive()
    rt = _runtime_symbols(d)
    outputs = _function_outputs(d, rt)
    params = [d["symbols"][n] for n in PARAMETER_NAMES]
    param_set = set(params)
    fast = recursive_terms()
    named = [e for _, e in fast["defs"]]
    every = ([e for name in _FUNCTIONS for e in outputs[name]] + named + fast["forcing"]
             + fast["bias"])
    names = sp.numbered_symbols("x")
    replacements, reduced = sp.cse(every, symbols=names, optimizations="basic")
    # hoist parameter-only intermediates into constants(b)
    const = {}
    for s, e in replacements:
        if e.free_symbols <= (param_set | set(const)):
            const[s] = e
    kname = {s: sp.Symbol(f"k{i}") for i, s in enumerate(const)}
    runtime = [(s, e.xreplace(kname)) for s, e in replacements if s not in const]
    reduced = [e.xreplace(kname) for e in reduced]
    printer = _Printer({"standard": "python3"})
    lines = [_HEADER.format(n_const=len(const))]
    lines.append(f"PARAMETER_NAMES = {PARAMETER_NAMES!r}")
    lines.append(f"N_CONSTANTS = {len(const)}\n\n")
    # constants
    lines.append("def constants(b):")
    lines.append('    """Parameter-only subexpressions of the equations, from the bicycle\'s')
    lines.append("    parameters ``b`` (PARAMETER_NAMES order); computed once per bicycle.\"\"\"")
    in_constants = set().union(*(e.free_symbols for e in const.values()))
    for i, p in enumerate(params):
        if p in in_constants:
            lines.append(f"    {p.name} = b[{i}]")
    n_par = len(PARAMETER_NAMES)
    lines.append(f"    k = np.empty({n_par + len(const)})")
    lines.append(f"    k[0:{n_par}] = b")
    for s, e in const.items():
        i = int(kname[s].name[1:])
        lines.append(f"    k{i} = {printer.doprint(e.xreplace(kname))}")
        lines.append(f"    k[{n_par + i}] = k{i}")
    lines.append("    return k\n\n")
    # runtime functions: each emits the closure of intermediates it needs
    exprs_of, k = {}, 0
    for name, (_, outs, _) in _FUNCTIONS.items():
        exprs_of[name] = list(zip(outs, reduced[k:k + len(outs)], strict=True))
        k += len(outs)
    # the named vectors of recursive_terms are intermediates too, defined by their reduced
    # expressions; then the forcing and bias they give
    runtime += [(symbol, e) for (symbol, _), e in zip(fast["defs"], reduced[k:], strict=False)]
    k += len(fast["defs"])
    exprs_of["recursive"] = list(zip([f"F{i}" for i in range(6)]
                                     + ["c_heading", "c_lateral", "c_normal"], reduced[k:],
                                     strict=True))
    deps = {s: e.free_symbols for s, e in runtime}
    expr_of = dict(runtime)
    # definition order: every intermediate after those it uses (depth first, in the order of
    # the common subexpressions, then of the named vectors)
    position = {s: i for i, (s, _) in enumerate(runtime)}
    order, seen = [], set()
    for root in (s for s, _ in runtime):
        stack = [(root, False)]
        while stack:
            node, ready = stack.pop()
            if ready:
                order.append(node)
                continue
            if node in seen:
                continue
            seen.add(node)
            stack.append((node, True))
            later = sorted((x for x in deps[node] if x in deps and x not in seen),
                           key=lambda x: position[x], reverse=True)
            stack.extend((x, False) for x in later)

    def closure(exprs):
        need = set()
        stack = [sym for e in exprs for sym in e.free_symbols if sym in deps]
        while stack:
            s = stack.pop()
            if s in need:
                continue
            need.add(s)
            stack.extend(x for x in deps[s] if x in deps)
        return need

    def emit(name, args, doc, outs, parts, defined=()):
        """One function: its parameter and constant loads, then each part: the intermediates
        of a group of outputs not yet computed and the outputs, or lines of its own."""
        groups = [p for p in parts if isinstance(p, list) and p and isinstance(p[0], tuple)]
        every = [e for g in groups for _, e in g]
        need = closure(every)
        exprs = [*every, *(expr_of[s] for s in need)]
        free = {x for e in exprs for x in e.free_symbols}
        used_k = sorted((x for x in free if x.name.startswith("k") and x.name[1:].isdigit()),
                        key=lambda x: int(x.name[1:]))
        used_p = [p for p in params if p in free]
        unknown = {x.name for x in free} - set(args) - {p.name for p in params} \
            - {x.name for x in used_k} - {s.name for s in need} - set(defined)
        if unknown:  # pragma: no cover - guards the derivation
            raise RuntimeError(f"{name} uses {sorted(unknown)}, not among its arguments")
        lines.append("@njit(**_JIT)")
        lines.append(f"def {name}({', '.join(args)}, k):")
        lines.append(f'    """{doc}')
        lines.append("")
        lines.append(f"    Returns ({', '.join(outs)}).")
        lines.append('    """')
        for p in used_p:
            lines.append(f"    {p.name} = k[{PARAMETER_NAMES.index(p.name)}]")
        for x in used_k:
            lines.append(f"    {x.name} = k[{int(x.name[1:]) + len(PARAMETER_NAMES)}]")
        done = set()
        for part in parts:
            if any(part is g for g in groups):
                need = closure([e for _, e in part]) - done
                done |= need
                for s in order:
                    if s in need:
                        lines.append(f"    {s.name} = {printer.doprint(expr_of[s])}")
                for o, e in part:
                    lines.append(f"    {o} = {printer.doprint(e)}")
            else:
                lines.extend(part)
        lines.append(f"    return ({', '.join(outs)},)\n\n")

    for name, (args, outs, doc) in _FUNCTIONS.items():
        emit(name, args, doc, outs, [exprs_of[name]])
    lines.extend(_reduced_system_source(printer))
    # the composed functions; the mass matrix' vanishing entries drop out of the reduction
    mass = exprs_of["dynamics_terms"][:21]
    zero = {(i, j) for (i, j), (_, e) in zip(((i, j) for i in range(6) for j in range(i, 6)),
                                             mass, strict=True) if e == 0}
    reduction, _ = _reduced_lines(printer, "M{i}{j}", "F{i}", zero)
    for name, (args, parts, doc, outs) in _COMPOSED.items():
        groups = []
        for part in parts:
            if part == "reduced":
                groups.append(reduction)
            elif isinstance(part, tuple):
                fn, which = part
                if fn == "mass":    # Kane's mass matrix; its vanishing entries are not needed
                    chosen = [(o, e) for o, e in exprs_of["dynamics_terms"][:21] if e != 0]
                else:
                    chosen = (exprs_of[fn] if which is None
                              else [exprs_of[fn][i] for i in which])
                groups.append(chosen)
            else:
                groups.append(part)
        emit(name, args, doc, outs, groups, defined=("yaw_rate", "pitch_rate", "front_spin"))
    return "\n".join(lines).rstrip() + "\n"


_HEADER = '''"""GENERATED by scripts/derive_nonlinear.py (SymPy, Kane's method) -- do not edit.

The nonlinear Whipple-Carvallo bicycle (Basu-Mandal, Chatterjee & Papadopoulos 2007; Moore
2012) on the Meijaard 2007 parameters: the front contact's height and constraint rows, Kane's
equations of the six-speed system, the constraints' velocity-product terms, the energies and the
rear hub's acceleration. Coordinates, speeds and loads: docs/nonlinear.md and the script's
docstring. Every runtime angle enters through its sine and cosine; ``k`` is
``constants(b)`` (the parameters, then {n_const} hoisted parameter-only subexpressions) as
packed by velosim.nonlinear.params. The functions compile for float64 and complex128 (the
complex-step linearisation).
"""

# ruff: noqa: E501

import numpy as np
from numba import njit

# Compiled like the other per-step kernels (no reference counting, no exception paths), and
# allowed to reassociate sums and contract multiply-adds (LLVM flags; not "fast math" in full:
# NaN and infinity keep their meaning). The generated sums are long; reassociation lets the
# compiler pair their independent terms, about 30 % faster, at the price of results that may
# differ from the printed order of operations in the last bits.
_JIT = {{"cache": True, "error_model": "numpy", "_nrt": False,
        "fastmath": {{"contract", "reassoc", "nsz", "arcp"}}}}
'''


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if the shipped equations differ from a fresh derivation")
    args = parser.parse_args(argv)
    text = generate_source()
    if args.check:
        same = TARGET.read_text() == text
        print("equations.py is up to date" if same else "equations.py differs from a fresh "
              "derivation: run python scripts/derive_nonlinear.py")
        return 0 if same else 1
    TARGET.write_text(text)
    # Numba's cache checks only the defining file: kernels that inline these equations
    # elsewhere in the package would keep the old code. Drop every cached kernel.
    stale = list(TARGET.parents[1].glob("**/__pycache__/*.nb[ic]"))
    for path in stale:
        path.unlink()
    print(f"wrote {TARGET} ({len(text.splitlines())} lines); {len(stale)} cached Numba "
          "kernels removed")
    return 0


if __name__ == "__main__":
    sys.exit(main())

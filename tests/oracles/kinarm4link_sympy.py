"""Independent test oracle: closed-form equations of motion of the Kinarm
exoskeleton 4-link (parallelogram) model, derived with sympy.physics.mechanics.

This module is used by the tests of ``armrobot`` as an *independent* reference.
It does not import ``armrobot`` and does not type in any known equation of
motion: the equations are derived symbolically (``LagrangesMethod``) from the
geometry of the linkage, the link masses/inertias and the motor rotor inertias,
then lambdified to numpy.

Model (horizontal plane, gravity plays no role, 2-D)
----------------------------------------------------
Frame: x = subject's right, y = forward; angles are global, counter-clockwise
seen from above, zero along +x.

Generalised coordinates: ``L1Ang`` (global angle of the upper-arm link L1) and
``L2Ang`` (global angle of the forearm link L2).

* L1 turns about the shoulder S (origin). Motor 1 drives L1 relative to the
  base; its rotor (reflected inertia ``MOTOR1_I``) turns with L1.
* L3 (crank, length ``L3_L``) turns about the shoulder axis at global angle
  ``L2Ang - L2_L5_ANGLE``. Motor 2 drives L3; its rotor (``MOTOR2_I``) turns
  with L3.
* L2 is pinned at the elbow E = S + L1 * (cos L1Ang, sin L1Ang).
* L2's rear extension L5 (length ``L3_L``, at angle ``-L2_L5_ANGLE`` from L2's
  axis) ends at E + L3_L*(cos(L2Ang-L2_L5_ANGLE), sin(...)).
* L4 (coupler, length L1, parallel to L1) joins L3's tip to L5's tip, so
  S - E - L5 tip - L3 tip is a parallelogram; L4's angle is L1Ang and its
  proximal joint is L3's tip.
* Centre of mass of link k: ``Lk_C_AXIAL`` along the link axis from its proximal
  joint (L1, L3: shoulder; L2: elbow; L4: L3's tip) plus ``Lk_C_ANTERIOR``
  along the axis turned +90 deg (CCW). ``Lk_I`` is the inertia about the COM.
* Virtual work of the motors: T1*dL1Ang + T2*d(L3 angle) = T1*dL1Ang +
  T2*dL2Ang. T1 is the torque on L1, T2 the torque on L3, both relative to the
  base (about the shoulder axis).

Left side (``side="left"``): the left exoskeleton is the mirror image of the
right one. With angles *still global counter-clockwise*, the equations keep the
same form provided every ``Lk_C_ANTERIOR`` and ``L2_L5_ANGLE`` are negated.
This module applies exactly that convention (a mirrored right-side motion
``q -> pi - q`` then gives negated torques, which ``__main__`` checks).

Parameters (``params`` dict, Kinarm names, SI units)
----------------------------------------------------
``L1_M, L1_I, L1_C_AXIAL, L1_C_ANTERIOR`` and the same for ``L2_``, ``L3_``,
``L4_``; ``L3_L``, ``L2_L5_ANGLE``, ``MOTOR1_I``, ``MOTOR2_I``, ``L1``, ``L2``.
All are required (``L2`` is used only by :func:`hand_position`); extra keys are
ignored.

The self-checks (power balance, independent numeric Euler-Lagrange, reduction to a
2-link arm, mirror symmetry, KE = ½ q'ᵀ M q') run under pytest
(tests/test_oracle_selfchecks.py), or by hand: ``python -m tests.oracles.kinarm4link_sympy``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any, Callable

import numpy as np
import sympy as sp
from sympy.physics import mechanics as me

__all__ = ["motor_torques", "kinetic_energy", "hand_position", "PARAM_NAMES"]

_LINK_KEYS = ("M", "I", "C_AXIAL", "C_ANTERIOR")
PARAM_NAMES: tuple[str, ...] = tuple(
    f"L{k}_{s}" for k in (1, 2, 3, 4) for s in _LINK_KEYS
) + ("L3_L", "L2_L5_ANGLE", "MOTOR1_I", "MOTOR2_I", "L1", "L2")

# Parameters entering the dynamics (everything except the forearm length L2).
_DYN_PARAMS: tuple[str, ...] = tuple(p for p in PARAM_NAMES if p != "L2")


@functools.lru_cache(maxsize=1)
def _derive() -> dict[str, Any]:
    """Derive the equations of motion once per process (a few seconds at most)."""
    P = {name: sp.Symbol(name, real=True) for name in PARAM_NAMES}
    q1, q2 = me.dynamicsymbols("q1 q2")
    q1d, q2d = me.dynamicsymbols("q1 q2", 1)
    q1dd, q2dd = me.dynamicsymbols("q1 q2", 2)
    T1, T2 = sp.symbols("T1 T2", real=True)
    a5 = P["L2_L5_ANGLE"]

    # Frames: N base; A = L1 (and L4, parallel to L1); B = L2; C = L3 crank.
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (q1, N.z))
    B = N.orientnew("B", "Axis", (q2, N.z))
    C = N.orientnew("C", "Axis", (q2 - a5, N.z))
    D = N.orientnew("D", "Axis", (q1, N.z))  # L4 frame, parallel to L1

    S = me.Point("S")
    S.set_vel(N, 0)
    E = S.locatenew("E", P["L1"] * A.x)            # elbow
    P3 = S.locatenew("P3", P["L3_L"] * C.x)        # L3 tip = L4 proximal joint
    P5 = E.locatenew("P5", P["L3_L"] * C.x)        # L5 tip (rear extension of L2)
    P5_via_L4 = P3.locatenew("P5b", P["L1"] * D.x)  # L4 distal end
    # Closure of the parallelogram (holds identically for this parametrisation).
    assert sp.simplify((P5.pos_from(S) - P5_via_L4.pos_from(S)).to_matrix(N)) == sp.zeros(3, 1)

    def com(name: str, origin: me.Point, frame: me.ReferenceFrame, k: int) -> me.Point:
        pt = origin.locatenew(
            name, P[f"L{k}_C_AXIAL"] * frame.x + P[f"L{k}_C_ANTERIOR"] * frame.y
        )
        pt.set_vel(N, pt.pos_from(S).dt(N))
        return pt

    G1 = com("G1", S, A, 1)
    G2 = com("G2", E, B, 2)
    G3 = com("G3", S, C, 3)
    G4 = com("G4", P3, D, 4)

    bodies = []
    for k, (G, F) in enumerate([(G1, A), (G2, B), (G3, C), (G4, D)], start=1):
        bodies.append(
            me.RigidBody(f"L{k}", G, F, P[f"L{k}_M"], (me.inertia(F, 0, 0, P[f"L{k}_I"]), G))
        )
    # Motor rotors: pure rotational inertia about the shoulder axis.
    S1 = S.locatenew("S1", 0 * N.x)
    S1.set_vel(N, 0)
    bodies.append(me.RigidBody("rotor1", S1, A, 0, (me.inertia(A, 0, 0, P["MOTOR1_I"]), S1)))
    bodies.append(me.RigidBody("rotor2", S1, C, 0, (me.inertia(C, 0, 0, P["MOTOR2_I"]), S1)))

    KE = sum(b.kinetic_energy(N) for b in bodies)
    Lag = me.Lagrangian(N, *bodies)
    # Motor torques on L1 and on L3 (reactions act on the fixed base N).
    loads = [(A, T1 * N.z), (C, T2 * N.z)]
    LM = me.LagrangesMethod(Lag, [q1, q2], forcelist=loads, frame=N)
    eoms = LM.form_lagranges_equations()  # d/dt(dL/dqd) - dL/dq - Q = 0

    # Replace time functions by plain symbols.
    th1, th2, w1, w2, a1, a2 = sp.symbols("th1 th2 w1 w2 a1 a2", real=True)
    rep = {q1dd: a1, q2dd: a2, q1d: w1, q2d: w2, q1: th1, q2: th2}
    eoms_s = me.msubs(eoms, rep)
    KE_s = me.msubs(KE, rep)
    sol = sp.solve(list(eoms_s), [T1, T2], dict=True)[0]
    tau = [sp.expand(sol[T1]), sp.expand(sol[T2])]

    # Mass matrix and velocity terms (exposed for inspection / tests).
    Mmat = sp.Matrix([[sp.diff(t, a) for a in (a1, a2)] for t in tau])

    pargs = [P[name] for name in _DYN_PARAMS]
    args = [th1, th2, w1, w2, a1, a2, *pargs]
    f_tau = sp.lambdify(args, tau, modules="numpy", cse=True)
    f_ke = sp.lambdify([th1, th2, w1, w2, *pargs], sp.expand(KE_s), modules="numpy", cse=True)
    f_M = sp.lambdify([th1, th2, *pargs], Mmat, modules="numpy", cse=True)
    return {
        "tau": f_tau,
        "ke": f_ke,
        "M": f_M,
        "tau_sym": tau,
        "ke_sym": KE_s,
        "M_sym": Mmat,
        "symbols": {"q": (th1, th2), "qd": (w1, w2), "qdd": (a1, a2), "params": P},
    }


def _side_params(params: Mapping[str, float], side: str) -> list[float]:
    """Return the dynamic parameter values in derivation order, applying the side convention."""
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    missing = [p for p in _DYN_PARAMS if p not in params]
    if missing:
        raise KeyError(f"missing Kinarm parameters: {missing}")
    vals = {p: float(params[p]) for p in _DYN_PARAMS}
    if side == "left":
        for k in (1, 2, 3, 4):
            vals[f"L{k}_C_ANTERIOR"] = -vals[f"L{k}_C_ANTERIOR"]
        vals["L2_L5_ANGLE"] = -vals["L2_L5_ANGLE"]
    return [vals[p] for p in _DYN_PARAMS]


def _bcast(values: list[Any], *inputs: Any) -> list[np.ndarray]:
    shape = np.broadcast_shapes(*(np.shape(x) for x in inputs))
    return [np.array(np.broadcast_to(np.asarray(v, dtype=float), shape)) for v in values]


def motor_torques(
    params: Mapping[str, float],
    L1Ang: Any,
    L2Ang: Any,
    L1Vel: Any,
    L2Vel: Any,
    L1Acc: Any,
    L2Acc: Any,
    side: str = "right",
) -> tuple[np.ndarray, np.ndarray]:
    """Motor torques (T1, T2) in N·m needed for the given motion (rad, rad/s, rad/s^2); arrays broadcast.

    T1 acts on L1 and T2 on the crank L3, both relative to the base. Angles are
    global and counter-clockwise for both sides; for ``side="left"`` all
    ``Lk_C_ANTERIOR`` and ``L2_L5_ANGLE`` are negated (mirror-image linkage).
    """
    d = _derive()
    pv = _side_params(params, side)
    ins = [np.asarray(x, dtype=float) for x in (L1Ang, L2Ang, L1Vel, L2Vel, L1Acc, L2Acc)]
    t1, t2 = d["tau"](*ins, *pv)
    t1, t2 = _bcast([t1, t2], *ins)
    return t1, t2


def kinetic_energy(
    params: Mapping[str, float],
    L1Ang: Any,
    L2Ang: Any,
    L1Vel: Any,
    L2Vel: Any,
    side: str = "right",
) -> np.ndarray:
    """Total kinetic energy (J) of links L1-L4 and both motor rotors (same side convention)."""
    d = _derive()
    pv = _side_params(params, side)
    ins = [np.asarray(x, dtype=float) for x in (L1Ang, L2Ang, L1Vel, L2Vel)]
    (ke,) = _bcast([d["ke"](*ins, *pv)], *ins)
    return ke


def mass_matrix(params: Mapping[str, float], L1Ang: float, L2Ang: float, side: str = "right") -> np.ndarray:
    """2x2 mass matrix d(T)/d(acc) at one configuration (helper for tests)."""
    d = _derive()
    return np.asarray(d["M"](float(L1Ang), float(L2Ang), *_side_params(params, side)), dtype=float)


def hand_position(
    params: Mapping[str, float], L1Ang: Any, L2Ang: Any, side: str = "right"
) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in m of the forearm tip: elbow + L2 along L2's axis (global CCW angles, any side)."""
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    a1 = np.asarray(L1Ang, dtype=float)
    a2 = np.asarray(L2Ang, dtype=float)
    l1, l2 = float(params["L1"]), float(params["L2"])
    x = l1 * np.cos(a1) + l2 * np.cos(a2)
    y = l1 * np.sin(a1) + l2 * np.sin(a2)
    x, y = _bcast([x, y], a1, a2)
    return x, y


# ---------------------------------------------------------------------------
# Self-checks (independent of the sympy derivation where stated)
# ---------------------------------------------------------------------------

def _example_params(rng: np.random.Generator | None = None) -> dict[str, float]:
    """Plausible Kinarm-like parameters; random perturbation if rng is given."""
    p = {
        "L1_M": 1.98, "L1_I": 0.0248, "L1_C_AXIAL": 0.180, "L1_C_ANTERIOR": 0.011,
        "L2_M": 1.22, "L2_I": 0.0213, "L2_C_AXIAL": 0.143, "L2_C_ANTERIOR": -0.006,
        "L3_M": 0.52, "L3_I": 0.0031, "L3_C_AXIAL": 0.042, "L3_C_ANTERIOR": 0.004,
        "L4_M": 0.73, "L4_I": 0.0137, "L4_C_AXIAL": 0.159, "L4_C_ANTERIOR": -0.003,
        "L3_L": 0.055, "L2_L5_ANGLE": 1.92, "MOTOR1_I": 0.0080, "MOTOR2_I": 0.0065,
        "L1": 0.30, "L2": 0.42,
    }
    if rng is not None:
        p = {k: v * rng.uniform(0.5, 1.5) for k, v in p.items()}
    return p


def _motion(t: np.ndarray, seed: int = 1) -> tuple[np.ndarray, ...]:
    """Random smooth motion (sum of sines) with exact derivatives."""
    r = np.random.default_rng(seed)
    out = []
    for base in (0.6, 1.9):
        amp = r.uniform(0.1, 0.5, 3)
        om = r.uniform(1.0, 6.0, 3)
        ph = r.uniform(0, 2 * np.pi, 3)
        s = np.sin(np.outer(t, om) + ph)
        c = np.cos(np.outer(t, om) + ph)
        out.append((base + s @ amp, c @ (amp * om), -(s @ (amp * om**2))))
    (q1, w1, a1), (q2, w2, a2) = out
    return q1, q2, w1, w2, a1, a2


def _numpy_kinetic_energy(p: Mapping[str, float], q: np.ndarray, qd: np.ndarray) -> float:
    """Brute-force KE, coded independently in numpy: COM velocities by numerical Jacobians."""
    l1, l3, a5 = p["L1"], p["L3_L"], p["L2_L5_ANGLE"]

    def u(a: float) -> np.ndarray:
        return np.array([np.cos(a), np.sin(a)])

    def perp(a: float) -> np.ndarray:
        return np.array([-np.sin(a), np.cos(a)])

    def coms(qq: np.ndarray) -> list[np.ndarray]:
        t1, t2 = qq
        t3 = t2 - a5
        elbow = l1 * u(t1)
        crank_tip = l3 * u(t3)
        # parallelogram closure sanity: L5 tip reached two ways
        assert np.allclose(elbow + l3 * u(t3), crank_tip + l1 * u(t1))
        off = lambda k, a: p[f"L{k}_C_AXIAL"] * u(a) + p[f"L{k}_C_ANTERIOR"] * perp(a)  # noqa: E731
        return [off(1, t1), elbow + off(2, t2), off(3, t3), crank_tip + off(4, t1)]

    h = 1e-6
    J = []
    for i in range(2):
        dq = np.zeros(2)
        dq[i] = h
        cp, cm = coms(q + dq), coms(q - dq)
        J.append([(a - b) / (2 * h) for a, b in zip(cp, cm)])
    vel = [J[0][k] * qd[0] + J[1][k] * qd[1] for k in range(4)]
    omega = [qd[0], qd[1], qd[1], qd[0]]  # L1, L2, L3 (crank), L4 (parallel to L1)
    ke = 0.0
    for k in range(4):
        ke += 0.5 * p[f"L{k+1}_M"] * vel[k] @ vel[k] + 0.5 * p[f"L{k+1}_I"] * omega[k] ** 2
    ke += 0.5 * p["MOTOR1_I"] * qd[0] ** 2 + 0.5 * p["MOTOR2_I"] * qd[1] ** 2
    return ke


def _numeric_euler_lagrange(
    p: Mapping[str, float], ke: Callable[[Mapping[str, float], np.ndarray, np.ndarray], float],
    q: Callable[[float], np.ndarray], qd: Callable[[float], np.ndarray], t: float,
) -> np.ndarray:
    """Generalised forces d/dt(dKE/dqd) - dKE/dq by nested finite differences."""
    hv, hq, ht = 1e-4, 1e-4, 1e-4

    def dKE_dqd(tt: float) -> np.ndarray:
        g = np.zeros(2)
        for i in range(2):
            e = np.zeros(2)
            e[i] = hv
            g[i] = (ke(p, q(tt), qd(tt) + e) - ke(p, q(tt), qd(tt) - e)) / (2 * hv)
        return g

    ddt = (dKE_dqd(t + ht) - dKE_dqd(t - ht)) / (2 * ht)
    dq = np.zeros(2)
    for i in range(2):
        e = np.zeros(2)
        e[i] = hq
        dq[i] = (ke(p, q(t) + e, qd(t)) - ke(p, q(t) - e, qd(t))) / (2 * hq)
    return ddt - dq


def _textbook_two_link(p: Mapping[str, float], q1, q2, w1, w2, a1, a2):
    """Standard planar 2-link arm in absolute angles, rotor inertias on both joints.

    The crank L3 still rotates with q2 about the shoulder, so its inertia about
    the shoulder (I3 + m3 c3^2) is lumped with rotor 2.
    """
    m1, m2, m3 = p["L1_M"], p["L2_M"], p["L3_M"]
    c1 = p["L1_C_AXIAL"] ** 2 + p["L1_C_ANTERIOR"] ** 2
    c2 = p["L2_C_AXIAL"] ** 2 + p["L2_C_ANTERIOR"] ** 2
    c3 = p["L3_C_AXIAL"] ** 2 + p["L3_C_ANTERIOR"] ** 2
    l1, ca, cp = p["L1"], p["L2_C_AXIAL"], p["L2_C_ANTERIOR"]
    M11 = p["L1_I"] + m1 * c1 + m2 * l1**2 + p["MOTOR1_I"]
    M22 = p["L2_I"] + m2 * c2 + p["L3_I"] + m3 * c3 + p["MOTOR2_I"]
    d = q2 - q1
    M12 = m2 * l1 * (ca * np.cos(d) - cp * np.sin(d))
    dM12 = m2 * l1 * (-ca * np.sin(d) - cp * np.cos(d))  # dM12/d(q2-q1)
    T1 = M11 * a1 + M12 * a2 + dM12 * w2**2
    T2 = M12 * a1 + M22 * a2 - dM12 * w1**2
    return T1, T2


# Bounds of the self-checks, about ten times what each measures (in brackets, on x86-64 glibc):
# the finite-difference checks are limited by their step sizes, the closed-form ones by rounding.
SELF_CHECK_BOUNDS = {
    "power balance": 3e-5,        # max|dKE/dt - P| / max|P| (3.6e-6: np.gradient's O(dt²) at 0.5 ms)
    "numpy KE": 5e-10,            # J (4.3e-11: the numerical Jacobians' O(h²) at h = 1e-6)
    "Euler-Lagrange": 5e-6,       # N·m (5.6e-7: nested central differences at 1e-4)
    "2-link reduction": 1e-13,    # N·m (5.3e-15; torques up to 14 N·m: a few ulps of rounding)
    "mirror torques": 5e-14,      # N·m (3.6e-15)
    "mirror energy": 2e-14,       # J (1.8e-15)
    "mirror hand": 5e-15,         # m (4.4e-16)
    "KE vs qd'Mqd": 1e-15,        # J (5.6e-17)
}


def power_balance_error(side: str, seed: int) -> tuple[float, float]:
    """(1) dKE/dt == T1 w1 + T2 w2 along a random smooth motion: (max|dKE/dt - P|, max|P|) in W."""
    p = _example_params(np.random.default_rng(seed + 10))
    t = np.linspace(0.0, 2.0, 4001)
    q1, q2, w1, w2, a1, a2 = _motion(t, seed)
    T1, T2 = motor_torques(p, q1, q2, w1, w2, a1, a2, side=side)
    ke = kinetic_energy(p, q1, q2, w1, w2, side=side)
    dke = np.gradient(ke, t, edge_order=2)
    power = T1 * w1 + T2 * w2
    return float(np.max(np.abs(dke - power)[5:-5])), float(np.max(np.abs(power)))


def euler_lagrange_errors() -> tuple[float, float]:
    """(2) An independent numpy KE and a numerical Euler-Lagrange against the sympy KE and torques
    (right side): (max|KE_np - KE_sym| in J, max|T_np - T_sym| in N·m)."""
    worst_ke = worst_tau = 0.0
    for seed in range(3):
        p = _example_params(np.random.default_rng(seed + 100))
        r = np.random.default_rng(seed + 200)
        om, ph, amp = r.uniform(1, 4, 2), r.uniform(0, 6, 2), r.uniform(0.2, 0.8, 2)
        base = np.array([0.5, 1.8])
        qf = lambda tt: base + amp * np.sin(om * tt + ph)  # noqa: E731
        qdf = lambda tt: amp * om * np.cos(om * tt + ph)  # noqa: E731
        qddf = lambda tt: -amp * om**2 * np.sin(om * tt + ph)  # noqa: E731
        for tt in (0.1, 0.7, 1.3):
            qq, ww, aa = qf(tt), qdf(tt), qddf(tt)
            worst_ke = max(worst_ke, abs(_numpy_kinetic_energy(p, qq, ww) - float(kinetic_energy(p, *qq, *ww))))
            tau_np = _numeric_euler_lagrange(p, _numpy_kinetic_energy, qf, qdf, tt)
            tau_sym = np.array([float(x) for x in motor_torques(p, *qq, *ww, *aa)])
            worst_tau = max(worst_tau, float(np.max(np.abs(tau_np - tau_sym))))
    return worst_ke, worst_tau


def _reduction_motions(n: int = 1000) -> tuple[np.ndarray, ...]:
    r = np.random.default_rng(8)
    return (r.uniform(-np.pi, np.pi, n), r.uniform(-np.pi, np.pi, n),
            r.normal(0, 3, n), r.normal(0, 3, n), r.normal(0, 20, n), r.normal(0, 20, n))


def two_link_reduction_errors() -> tuple[float, float, float]:
    """(3) L3_L = 0, L4 massless, L2_L5_ANGLE = 0 is the textbook planar 2-link arm: max|T - T_2link|
    (N·m) with the crank's mass and the rotors, then without them; and max|T_2link| (N·m)."""
    p = _example_params(np.random.default_rng(7))
    p.update(L3_L=0.0, L2_L5_ANGLE=0.0, L4_M=0.0, L4_I=0.0)
    args = _reduction_motions()
    out = []
    for q in (p, dict(p, L3_M=0.0, L3_I=0.0, MOTOR1_I=0.0, MOTOR2_I=0.0)):
        T1, T2 = motor_torques(q, *args)
        R1, R2 = _textbook_two_link(q, *args)
        out.append(max(np.max(np.abs(T1 - R1)), np.max(np.abs(T2 - R2))))
    R1, R2 = _textbook_two_link(p, *args)
    return float(out[0]), float(out[1]), float(max(np.max(np.abs(R1)), np.max(np.abs(R2))))


def mirror_errors() -> tuple[float, float, float]:
    """(4) The left-side motion q_L = pi - q_R gives T_L = -T_R, the same KE, the mirrored hand:
    (max|T_L + T_R| in N·m, max|KE_L - KE_R| in J, hand mirror error in m)."""
    p = _example_params(np.random.default_rng(9))
    q1, q2, w1, w2, a1, a2 = _reduction_motions()
    TR = motor_torques(p, q1, q2, w1, w2, a1, a2, side="right")
    TL = motor_torques(p, np.pi - q1, np.pi - q2, -w1, -w2, -a1, -a2, side="left")
    errm = max(np.max(np.abs(TL[0] + TR[0])), np.max(np.abs(TL[1] + TR[1])))
    kR = kinetic_energy(p, q1, q2, w1, w2, side="right")
    kL = kinetic_energy(p, np.pi - q1, np.pi - q2, -w1, -w2, side="left")
    xR, yR = hand_position(p, q1, q2, side="right")
    xL, yL = hand_position(p, np.pi - q1, np.pi - q2, side="left")
    errh = max(np.max(np.abs(xL + xR)), np.max(np.abs(yL - yR)))
    return float(errm), float(np.max(np.abs(kL - kR))), float(errh)


def consistency() -> tuple[float, bool, tuple[int, ...]]:
    """(5) KE == 0.5 qd^T M qd (J), M symmetric, and the torques broadcast their inputs' shapes."""
    p = _example_params(np.random.default_rng(9))
    qq, ww = np.array([0.4, 2.1]), np.array([1.3, -0.7])
    M = mass_matrix(p, *qq)
    errk = abs(0.5 * ww @ M @ ww - float(kinetic_energy(p, *qq, *ww)))
    T1, _ = motor_torques(p, np.zeros((3, 1)), np.zeros(4), 0.0, 0.0, 0.0, 0.0)
    return float(errk), bool(np.allclose(M, M.T, rtol=0, atol=1e-15)), T1.shape


def _main() -> None:
    import time

    t0 = time.perf_counter()
    _derive()
    print(f"sympy derivation: {time.perf_counter() - t0:.2f} s")
    b = SELF_CHECK_BOUNDS
    for side in ("right", "left"):
        for seed in (1, 2):
            err, power = power_balance_error(side, seed)
            print(f"[1] power balance ({side}, seed {seed}): max|dKE/dt - P| = {err:.3e} W (max|P| = {power:.3f} W)")
            assert err <= b["power balance"] * power
    worst_ke, worst_tau = euler_lagrange_errors()
    print(f"[2] independent numpy KE: max|KE_np - KE_sym| = {worst_ke:.3e} J")
    print(f"[2] numeric Euler-Lagrange: max|T_np - T_sym| = {worst_tau:.3e} N·m")
    assert worst_ke <= b["numpy KE"] and worst_tau <= b["Euler-Lagrange"]
    err2, err3, peak = two_link_reduction_errors()
    print(f"[3] 2-link reduction (n=1000): max|T - T_2link| = {err2:.3e} N·m (max|T| = {peak:.2f} N·m); "
          f"no rotors/crank mass: {err3:.3e} N·m")
    assert max(err2, err3) <= b["2-link reduction"]
    errm, errk, errh = mirror_errors()
    print(f"[4] mirror symmetry: max|T_L + T_R| = {errm:.3e} N·m, max|KE_L - KE_R| = {errk:.3e} J, "
          f"hand mirror err = {errh:.3e} m")
    assert errm <= b["mirror torques"] and errk <= b["mirror energy"] and errh <= b["mirror hand"]
    errk, symmetric, shape = consistency()
    print(f"[5] KE vs 0.5 qd'Mqd: {errk:.3e} J; M symmetric: {symmetric}; broadcast shape {shape}")
    assert errk <= b["KE vs qd'Mqd"] and symmetric and shape == (3, 4)
    print("all oracle self-checks passed")


if __name__ == "__main__":
    _main()

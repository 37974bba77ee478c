"""Forward, inverse and mixed dynamics of a plant.

* Inverse dynamics at a consistent state (q, q', q''): the loads u at chosen
  coordinates solve  M q'' - f(q, q') = S u - C_q^T μ  (μ: constraint forces).
* Mixed dynamics: coordinates prescribed from a time series (as many as the
  model has DOF) are assembled, differentiated and passed to inverse dynamics
  sample by sample, so the loads are exactly those at the prescribed
  coordinates; loads of actuators elsewhere are part of f.
* Forward dynamics: Exudyn's implicit generalized-α integrator (spectral radius
  1, i.e. the energy-conserving trapezoidal rule) on the index-3 DAE, with
  actuator loads interpolated linearly between their samples, on the plant's
  stepping system (:mod:`.stepping`: the same equations, built for speed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from armrobot.errors import ArmrobotError

from .assembly import Assembler, solve
from .hermite import hermite
from .motion import DEFAULT_CUTOFF_HZ, differentiate
from armrobot.models.rules import tree_path

from .stepping import SteppingPlant, equal_steps, weld_wrench_of
from .system import Plant, shown_in

Progress = Callable[[int, int], None]  # progress(done, total) of a long loop, e.g. armrobot.progress.meter's


@dataclass
class Motion:
    """Coordinates (rad, m), rates and accelerations at sample times (s); arrays are (samples, n)."""

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray | None = None

    def coordinate(self, plant: Plant, name: str) -> np.ndarray:
        """The time series of one coordinate."""
        return self.q[:, plant.index[name]]


class _Only:
    """A view of a plant with only some coordinates, for :func:`check_ranges`."""

    def __init__(self, plant: Plant, coordinates):
        self.description, self.coordinates = plant.description, coordinates


def check_ranges(plant: Plant, times: np.ndarray, q: np.ndarray, what: str) -> None:
    """Raise if a coordinate with a documented range leaves it (e.g. towards a dead centre),
    naming the first sample at which one does and the coordinate (the first in order there)."""
    first = None
    for i, c in enumerate(plant.coordinates):
        if c.range is None:
            continue
        lo, hi = c.range
        out = np.flatnonzero((q[:, i] < lo - 1e-9) | (q[:, i] > hi + 1e-9))
        if out.size and (first is None or out[0] < first[0]):
            first = (int(out[0]), i)
    if first is not None:
        k, i = first
        lo, hi = plant.coordinates[i].range
        scale, _ = shown_in(plant.coordinates[i])
        raise ArmrobotError(f"{where(plant, times, q, k, i, what)} is outside its range "
                            f"[{lo * scale:.4g}, {hi * scale:.4g}]")


def where(plant: Plant, times: np.ndarray, q: np.ndarray, k: int, i: int, what: str) -> str:
    """``<model>: <what>: coordinate 'c' = <value> deg at sample k (t = … s)``: the one way every
    route (reduced and full plant, CLI and API) says where a motion went wrong."""
    c = plant.coordinates[i]
    scale, unit = shown_in(c)
    return (f"{plant.description.label}: {what}: coordinate {c.name!r} = {q[k, i] * scale:.4g}{unit} at sample {k} "
            f"(t = {times[k]:g} s)")


def check_trajectory(plant: Plant, times: np.ndarray, q: np.ndarray, what: str) -> None:
    """:func:`check_ranges` up to the first sample that is not finite, then that sample: the
    coordinate, its value and the time where an integration left its ranges or diverged."""
    finite = np.isfinite(q).all(axis=1)
    end = q.shape[0] if finite.all() else int(np.argmin(finite))
    check_ranges(plant, times[:end], q[:end], what)
    if end < q.shape[0]:
        i = int(np.flatnonzero(~np.isfinite(q[end]))[0])
        raise ArmrobotError(f"{where(plant, times, q, end, i, what)} is not finite: the integration diverged")


def check_mass(plant: Plant, q: np.ndarray) -> None:
    """Refuse (DescriptionError naming the model and its file) a model whose mass matrix is singular
    on the motions its constraints allow at `q`: a coordinate that moves no mass or inertia has no
    defined acceleration, so its forward dynamics diverge and its torques are not numbers."""
    from scipy.linalg import null_space

    from armrobot.errors import DescriptionError

    if not np.all(np.isfinite(q)):
        return  # a diverged state says nothing about the model
    free = null_space(plant.constraint_jacobian(q)) if plant.rows else np.eye(plant.n)
    reduced = free.T @ plant.mass_matrix(q) @ free  # Exudyn gives NaN for a body of no mass
    if not free.size:
        return
    if np.all(np.isfinite(reduced)):
        eigenvalues = np.linalg.eigvalsh((reduced + reduced.T) / 2)
        massless = int((eigenvalues <= MASSLESS * max(float(eigenvalues.max()), 0.0)).sum())
    else:
        massless = free.shape[1]
    if massless:
        raise DescriptionError(f"{plant.description.label}: the model has no mass to move in {massless} of its "
                               f"{free.shape[1]} degree(s) of freedom (its mass matrix is singular): give its bodies "
                               "mass and inertia, or its motors rotor inertia")


MASSLESS = 1e-12  # an eigenvalue of the constrained mass matrix this far below its largest: no mass there


def inverse_dynamics(plant: Plant, q: np.ndarray, v: np.ndarray, a: np.ndarray, at: list[str]) -> np.ndarray:
    """Loads (N·m or N) needed at coordinates `at` for the consistent state (q, q', q'')."""
    return inverse_dynamics_with_multipliers(plant, q, v, a, at)[0]


def inverse_dynamics_with_multipliers(plant: Plant, q: np.ndarray, v: np.ndarray, a: np.ndarray,
                                      at: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Loads at coordinates `at` and the constraint multipliers μ (one per :attr:`Plant.rows`);
    the constraints' generalised force is -C_qᵀ μ."""
    M = plant.mass_matrix(q)
    f = plant.generalized_forces(q, v)
    C = plant.constraint_jacobian(q)
    S = np.zeros((plant.n, len(at)))
    for k, name in enumerate(at):
        S[plant.index[name], k] = 1.0
    A = np.hstack([S, -C.T])
    rhs = M @ a - f
    x = solve(A, rhs)
    scale = max(1.0, float(np.abs(rhs).max()))
    if np.abs(A @ x - rhs).max() > 1e-8 * scale:
        raise ArmrobotError(f"{plant.description.label}: loads at {at} cannot produce this motion "
                            f"(prescribe as many independent coordinates as the model has DOF)")
    return x[: len(at)], x[len(at):]


def prescribed_motion(plant: Plant, times: np.ndarray, values: dict[str, np.ndarray],
                      rates: dict[str, np.ndarray] | None = None, accelerations: dict[str, np.ndarray] | None = None,
                      cutoff_hz: float = DEFAULT_CUTOFF_HZ, progress: Progress | None = None) -> Motion:
    """Full, loop-consistent motion from prescribed coordinate time series (rad or m).

    Rates and accelerations that are given are used as they are. Without rates,
    rates and accelerations come from the smoothing spline of the values (and the
    smoothed values are used, so that the three stay consistent); with rates but no
    accelerations, the accelerations come from the spline of the rates. `progress(done, total)`
    hears of every sample assembled.
    """
    names = list(values)
    assembler = Assembler(plant, names)
    times = np.asarray(times, dtype=float)
    P, Pd, Pdd = prescribed_series(plant, times, values, rates, accelerations, cutoff_hz)
    N = times.size
    q, v, a = np.zeros((N, plant.n)), np.zeros((N, plant.n)), np.zeros((N, plant.n))
    guess = None
    for i in range(N):
        q[i], _ = assembler.positions(P[i], guess)
        v[i] = assembler.velocities(q[i], Pd[i])
        a[i] = assembler.accelerations(q[i], v[i], Pdd[i])
        # Continuation: a first-order prediction of the next sample is the next initial guess.
        guess = q[i] + v[i] * (times[i + 1] - times[i]) if i + 1 < N else None
        if progress is not None:
            progress(i + 1, N)
    check_ranges(plant, times, q, "prescribed motion")
    return Motion(times, q, v, a)


def prescribed_series(plant: Plant, times: np.ndarray, values: dict[str, np.ndarray],
                      rates: dict[str, np.ndarray] | None = None, accelerations: dict[str, np.ndarray] | None = None,
                      cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The prescribed coordinates' values, rates and accelerations (samples × prescribed) as
    :func:`prescribed_motion` uses them, their ranges checked."""
    names = list(values)
    P = np.column_stack([values[n] for n in names])
    prescribed = [plant.coordinates[plant.index[n]] for n in names]
    check_ranges(_Only(plant, prescribed), times, P, "prescribed motion")
    rates, accelerations = rates or {}, accelerations or {}
    if all(n in rates for n in names):
        Pd = np.column_stack([rates[n] for n in names])
        # given rates are used as they are; accelerations, unless given, by differentiating them
        Pdd = (np.column_stack([accelerations[n] for n in names]) if all(n in accelerations for n in names)
               else np.column_stack([differentiate(times, Pd[:, k], cutoff_hz)[1] for k in range(len(names))]))
    else:
        smooth = [differentiate(times, P[:, k], cutoff_hz) for k in range(len(names))]
        P = np.column_stack([s[0] for s in smooth])
        Pd = np.column_stack([s[1] for s in smooth])
        Pdd = (np.column_stack([accelerations[n] for n in names]) if all(n in accelerations for n in names)
               else np.column_stack([s[2] for s in smooth]))
    return P, Pd, Pdd


@dataclass
class MixedResult:
    """Mixed dynamics: the motion, the loads at the prescribed coordinates (samples × prescribed,
    N·m or N), the applied loads of the other actuators, and the constraint multipliers."""

    motion: Motion
    prescribed: list[str]
    loads: np.ndarray
    applied: dict[str, np.ndarray]
    multipliers: np.ndarray | None  # the full plant's; the reduced plant gives the welds and joint loads instead
    welds: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None  # name -> force, moment, frame_a
    joints: dict[str, np.ndarray] | None = None  # coordinate -> what acts at its joint besides the welds

    def wrench(self, plant: Plant, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Weld `name`'s force (N) and moment (N·m, about frame_a's origin) on its body_a, in ground,
        and frame_a's rotation, at every sample: (samples × 3, samples × 3, samples × 3 × 3)."""
        if self.welds is not None:
            return self.welds[name]
        wrenches = [weld_wrench(plant, q, mu, name) for q, mu in zip(self.motion.q, self.multipliers)]
        return tuple(np.array([w[k] for w in wrenches]) for k in range(3))


def mixed_dynamics(plant: Plant, times: np.ndarray, values: dict[str, np.ndarray],
                   rates: dict[str, np.ndarray] | None = None, accelerations: dict[str, np.ndarray] | None = None,
                   loads: dict[str, np.ndarray] | None = None,
                   cutoff_hz: float = DEFAULT_CUTOFF_HZ, progress: Progress | None = None) -> MixedResult:
    """Prescribe coordinates (as many as the DOF) from time series and compute the loads
    needed at exactly those coordinates; `loads` are time series of other actuators
    (by actuator name), applied as given. `progress(done, total)` hears of the full plant's
    samples (assembled, then solved: total twice the samples); the reduced plant's closed form
    does not call it."""
    if plant.reduced is not None:  # the exact reduced plant was chosen for this plant: closed form, in C
        result = plant.reduced.mixed(np.asarray(times, dtype=float), values, rates, accelerations, loads, cutoff_hz)
        if result is not None:
            return result
    N = np.asarray(times).size
    assembled = None if progress is None else (lambda done, _: progress(done, 2 * N))
    motion = prescribed_motion(plant, times, values, rates, accelerations, cutoff_hz, assembled)
    names = list(values)
    out, mu = np.zeros((N, len(names))), np.zeros((N, len(plant.rows)))
    loads = {k: np.asarray(u, dtype=float) for k, u in (loads or {}).items()}
    for i in range(N):
        plant.set_loads({k: float(u[i]) for k, u in loads.items()})
        out[i], mu[i] = inverse_dynamics_with_multipliers(plant, motion.q[i], motion.v[i], motion.a[i], names)
        if progress is not None:
            progress(N + i + 1, 2 * N)
    plant.set_loads({})
    return MixedResult(motion, names, out, loads, mu)


def state_multipliers(plant: Plant, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Constraint multipliers μ (one per :attr:`Plant.rows`) of the DAE at state (q, q') under
    the plant's current loads: [M Cᵀ; C 0] [q''; μ] = [f; γ] with γ = -(C q')_q q'."""
    M = plant.mass_matrix(q)
    f = plant.generalized_forces(q, v)
    C = plant.constraint_jacobian(q)
    rows = np.array([k for k, r in enumerate(plant.rows) if not r.name.endswith(".locked")], dtype=int)
    gamma = np.zeros(len(plant.rows))
    gamma[rows] = -Assembler(plant, []).convective_term(q, v)
    n, m = plant.n, len(plant.rows)
    A = np.block([[M, C.T], [C, np.zeros((m, m))]])
    x = solve(A, np.concatenate([f, gamma]))
    return x[n:]


def joint_loads(plant: Plant, result: MixedResult, coordinates: list[str]) -> dict[str, np.ndarray]:
    """Load (N·m or N) acting at each of `coordinates` over a mixed-dynamics result: actuators
    (computed and applied), passive moments, and for a locked coordinate the reaction of its lock."""
    desc, motion = plant.description, result.motion
    if result.joints is not None and all(c in result.joints for c in coordinates):
        return {c: result.joints[c] for c in coordinates}
    out = {c: np.zeros(motion.times.size) for c in coordinates}
    for k, name in enumerate(result.prescribed):
        if name in out:
            out[name] += result.loads[:, k]
    for actuator, u in result.applied.items():
        c = desc.actuator(actuator).coordinate
        if c in out and c not in result.prescribed:
            out[c] += u
    for m in desc.passive_moments + desc.frictions:
        if m.coordinate in out:
            i = plant.index[m.coordinate]
            out[m.coordinate] += [m.moment(q, v) for q, v in zip(motion.q[:, i], motion.v[:, i])]
    for k, row in enumerate(plant.rows):
        c = row.name[: -len(".locked")] if row.name.endswith(".locked") else None
        if c in out:  # a lock row is C = ±(q_c - value): its generalised force on q_c is -C_qᵀ μ
            i = plant.index[c]
            sign = plant.constraint_jacobian(motion.q[0])[k, i]  # ±1 whatever the state: a coordinate lock
            out[c] += -sign * result.multipliers[:, k]
    return out


def weld_wrench(plant: Plant, q: np.ndarray, multipliers: np.ndarray, name: str, h: float = 1e-6
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force (N) and moment (N·m, about frame_a's origin) that weld `name` exerts on its
    body_a, in ground, and frame_a's rotation (to express them in that frame).

    From virtual work: the weld's generalised force -C_wᵀ μ on the coordinates
    that move body_a equals J_aᵀ (F, M), J_a being frame_a's velocity Jacobian.
    """
    desc = plant.description
    constraint = next(c for c in desc.constraints if c.name == name)
    rows = [k for k, r in enumerate(plant.rows) if r.name.startswith(f"{name}.")]
    C = plant.constraint_jacobian(q)
    generalized = -C[rows].T @ multipliers[rows]
    path = [i for j in tree_path(desc, constraint.body_a) for i in plant.joint_coordinates[j]]
    marker = plant.constraint_markers[name][0]
    plant.set_state(q)
    R0, _ = plant.frame_pose(marker)
    J = np.zeros((6, len(path)))
    for k, i in enumerate(path):
        poses = []
        for sign in (1.0, -1.0):
            dq = q.copy()
            dq[i] += sign * h
            plant.set_state(dq)
            poses.append(plant.frame_pose(marker))
        (Rp, pp), (Rm, pm) = poses
        W = (Rp - Rm) @ R0.T / (2 * h)
        J[:3, k] = (pp - pm) / (2 * h)
        J[3:, k] = [W[2, 1], W[0, 2], W[1, 0]]
    wrench = np.linalg.lstsq(J.T, generalized[path], rcond=None)[0]
    return wrench[:3], wrench[3:], R0


def kinetic_energy(plant: Plant, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic energy ½ q'ᵀ M q' (J), rotor inertias included."""
    return 0.5 * float(v @ plant.mass_matrix(q) @ v)


def forward_dynamics(plant: Plant, times: np.ndarray, loads: dict[str, np.ndarray], q0: np.ndarray,
                     v0: np.ndarray, max_step: float = 1e-3,
                     controller: Callable[[float, np.ndarray, np.ndarray], dict[str, float]] | None = None,
                     progress: Progress | None = None) -> Motion:
    """Integrate from the consistent state (q0, v0) over `times` (s) with actuator load samples.

    Loads are interpolated linearly between samples; the integrator takes equal
    steps of at most `max_step` (s); the motion at the sample times comes from
    cubic Hermite interpolation of the steps. A `controller` (t, q, q') -> loads by
    actuator is sampled at the start of every step and held over it (a digital
    controller at 1 / max_step Hz); its loads add to the sampled ones. `progress(done, total)`
    hears of every step taken in Python (the full plant's; the reduced plant's with a controller).
    """
    times = np.asarray(times, dtype=float)
    if plant.reduced is not None:  # the exact reduced plant was chosen for this plant (it checks the loads)
        return plant.reduced.forward(times, loads, q0, v0, max_step, controller, progress)
    check_loads(times, loads)
    span, t0 = float(times[-1] - times[0]), float(times[0])
    steps = equal_steps(span, max_step)
    h = span / steps
    series = {k: np.asarray(u, dtype=float) for k, u in loads.items()}

    def sampled(t: float) -> dict[str, float]:
        return {k: float(np.interp(t, times, u)) for k, u in series.items()}

    fast = stepping_plant(plant, h)
    fast.set_loads(sampled(t0))  # the consistent start accelerations see the loads at t0
    fast.set_state(q0, v0, t0)
    Q, V = np.zeros((steps + 1, plant.n)), np.zeros((steps + 1, plant.n))
    Q[0], V[0] = fast.state()
    for k in range(steps):
        # loads at the step's end time, where the integrator's equations hold; the
        # controller's sampled at the step's start and held over it
        u = sampled(t0 + (k + 1) * h)
        if controller is not None:
            for name, value in controller(t0 + k * h, Q[k], V[k]).items():
                u[name] = u.get(name, 0.0) + value
        fast.set_loads(u)
        try:
            fast.advance(h, 1)
        except ArmrobotError:
            reached = t0 + h * np.arange(k + 1)
            check_trajectory(plant, reached, Q[: k + 1], "forward dynamics")
            moved = int(np.argmax(np.abs(Q[k] - Q[max(k - 1, 0)])))  # the coordinate of the last step's run-away
            raise ArmrobotError(f"{where(plant, reached, Q, k, moved, 'forward dynamics')} is its last value before "
                                "Newton's iteration did not converge (has the linkage reached a dead centre or left "
                                "its coordinate ranges?)") from None
        Q[k + 1], V[k + 1] = fast.state()
        if progress is not None:
            progress(k + 1, steps)
    t = t0 + h * np.arange(steps + 1)
    plant.recorded = (np.column_stack([t - t0, Q]), np.column_stack([t - t0, V]))
    check_trajectory(plant, t, Q, "forward dynamics")
    return Motion(times, *hermite(t, Q, V, times))


def check_loads(times: np.ndarray, loads: dict[str, np.ndarray]) -> None:
    """Raise on the first load sample that is not finite, naming the load and the time (s)."""
    for name, u in loads.items():
        if not np.all(np.isfinite(u)):
            bad = int(np.flatnonzero(~np.isfinite(u))[0])
            raise ArmrobotError(f"load {name!r}: sample {bad} (t = {times[bad]:g} s) is not finite")


def stepping_plant(plant: Plant, max_step: float = 1e-3) -> SteppingPlant:
    """The plant's stepping plant (built once per plant and kept), with internal steps of at most `max_step` (s)."""
    fast = getattr(plant, "_stepping", None)
    if fast is None:
        fast = plant._stepping = SteppingPlant(plant, max_step)
    fast.max_step = float(max_step)
    return fast


def weld_reaction(plant: Plant, q: np.ndarray, multipliers: np.ndarray, name: str
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`weld_wrench` read from the weld's multipliers directly (no differentiation): the
    translational rows are ground-frame position differences, so their multipliers are the force
    (N); the rotational rows give the moment (N·m) in frame_a."""
    rows = [k for k, r in enumerate(plant.rows) if r.name.startswith(f"{name}.")]
    plant.set_state(q)
    R0, _ = plant.frame_pose(plant.constraint_markers[name][0])
    mu = np.asarray(multipliers)[rows]
    return (*weld_wrench_of(R0, mu), R0)

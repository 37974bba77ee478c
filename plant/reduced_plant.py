"""The reduced plant at run time: the reduced equations integrated with a fixed-step RK4.

State: the two independent coordinates θ (rad) and their rates θ' (rad/s). Actuator
loads act on their coordinates through the exact kinematic map (S's rows), friction and
passive moments on theirs (:class:`~armrobot.plant.reduced.ForceMap`). The full model's
coordinates and rates follow at any time from q = φ(θ), q' = S θ', so outputs that need
the full model (hand position, weld wrench, arm coordinates) are evaluated on the full
plant at communication points only.

The integrator is the classical explicit Runge–Kutta method of order 4 on scalar floats
(a 2×2 system solved in closed form): no Exudyn call and no numpy array inside a step.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from armrobot.errors import ArmrobotError

from .dynamics import Motion, check_loads, check_trajectory, equal_steps
from .reduced import ForceMap, NotReducible, ReducedEquations, derive
from .stepping import SteppingPlant
from .system import Plant, shown_in

State = tuple[float, float, float, float]  # θ1, θ2 (rad), θ1', θ2' (rad/s)
PLANTS = ("reduced", "full")


class ReducedPlant:
    """The reduced equations of `plant`'s description, with the full plant kept for outputs."""

    def __init__(self, equations: ReducedEquations, plant: Plant):
        if tuple(plant.names) != tuple(equations.names):
            raise ArmrobotError(f"{plant.description.label}: reduced equations derived for other coordinates "
                                f"({equations.model})")
        self.equations, self.plant = equations, plant
        self.forces = ForceMap(equations, plant.description)
        self.prescribed = [plant.index[n] for n in equations.coordinates]
        self._actuator_rows = {a.name: equations.row(a.coordinate) for a in plant.description.actuators}
        self._acceleration = _acceleration_function(equations.terms, self.forces)

    @staticmethod
    def of(plant: Plant) -> "ReducedPlant":
        """Derive and check the reduced equations of `plant` (raises NotReducible)."""
        return ReducedPlant(derive(plant.description)[0], plant)

    # -- loads and accelerations --------------------------------------------------
    def reduced_loads(self, loads: dict[str, float]) -> tuple[float, float]:
        """Reduced generalised force (N·m) of actuator loads by actuator name (generalised, as
        :meth:`Plant.set_loads` takes them)."""
        u1 = u2 = 0.0
        for name, value in loads.items():
            row = self._actuator_rows.get(name)
            if row is None:
                raise ArmrobotError(f"{self.plant.description.label}: unknown actuator {name!r}")
            u1, u2 = u1 + row[0] * value, u2 + row[1] * value
        return u1, u2

    def acceleration(self, t1: float, t2: float, w1: float, w2: float, u1: float, u2: float
                     ) -> tuple[float, float]:
        """θ'' (rad/s²) at θ, θ' under the reduced actuator load (u1, u2) (N·m)."""
        return self._acceleration(t1, t2, w1, w2, u1, u2)

    # -- integration ----------------------------------------------------------------
    def rk4_step(self, x: State, h: float, u0: tuple[float, float], um: tuple[float, float],
                 u1: tuple[float, float]) -> State:
        """One RK4 step of length h (s) with the reduced loads at its start, middle and end."""
        acc = self._acceleration
        t1, t2, w1, w2 = x
        a1, a2 = acc(t1, t2, w1, w2, *u0)
        hh = 0.5 * h
        p1, p2, v1, v2 = w1 + hh * a1, w2 + hh * a2, w1, w2
        b1, b2 = acc(t1 + hh * w1, t2 + hh * w2, p1, p2, *um)
        c1, c2 = acc(t1 + hh * p1, t2 + hh * p2, w1 + hh * b1, w2 + hh * b2, *um)
        q1, q2 = w1 + hh * b1, w2 + hh * b2
        e1, e2 = w1 + h * c1, w2 + h * c2
        d1, d2 = acc(t1 + h * q1, t2 + h * q2, e1, e2, *u1)
        s = h / 6.0
        return (t1 + s * (v1 + 2.0 * p1 + 2.0 * q1 + e1), t2 + s * (v2 + 2.0 * p2 + 2.0 * q2 + e2),
                w1 + s * (a1 + 2.0 * b1 + 2.0 * c1 + d1), w2 + s * (a2 + 2.0 * b2 + 2.0 * c2 + d2))

    def advance(self, x: State, span: float, loads: tuple[float, float], max_step: float) -> State:
        """Integrate over `span` (s) with constant reduced loads, in equal steps of at most `max_step`."""
        steps = equal_steps(span, max_step)
        h = span / steps
        for _ in range(steps):
            x = self.rk4_step(x, h, loads, loads, loads)
        if not all(map(math.isfinite, x)):
            raise ArmrobotError(f"{self.plant.description.label}: reduced plant diverged (state {x})")
        return x

    def forward(self, times: np.ndarray, loads: dict[str, np.ndarray], q0: np.ndarray, v0: np.ndarray,
                max_step: float = 1e-3, controller=None) -> Motion:
        """:func:`reduced_forward` of this plant (what forward dynamics calls once it is chosen)."""
        return reduced_forward(self, times, loads, q0, v0, max_step, controller)

    # -- between reduced and full states -------------------------------------------
    def reduced_state(self, q: np.ndarray, v: np.ndarray) -> State:
        """θ, θ' of a full state (q, q')."""
        i, j = self.prescribed
        return float(q[i]), float(q[j]), float(v[i]), float(v[j])

    def full_state(self, x: State) -> tuple[np.ndarray, np.ndarray]:
        """Full coordinates q = φ(θ) (rad, m) and rates q' = S θ' of a reduced state."""
        return self.equations.coordinates_at(x[:2]), self.equations.rates_at(x[2:])


def select(plant: Plant, choice: str | None = None, equations: ReducedEquations | None = None
           ) -> tuple[ReducedPlant | None, str]:
    """The plant to integrate `plant`'s description with, and one line saying which and why.

    `choice` 'reduced' requires the reduced plant (NotReducible when its check fails), 'full'
    takes the full plant, None the reduced plant wherever its check passes. `equations`
    derived earlier for the same description skip the derivation.
    """
    if choice not in (None, *PLANTS):
        raise ArmrobotError(f"plant must be one of {', '.join(PLANTS)}, got {choice!r}")
    label = plant.description.label
    if choice == "full":
        return None, f"{label}: plant: full (as requested)"
    try:
        reduced = ReducedPlant(equations or derive(plant.description)[0], plant)
    except NotReducible as e:
        if choice == "reduced":
            raise
        return None, f"{label}: plant: full ({e})"
    eq = reduced.equations
    return reduced, (f"{label}: plant: reduced (exact; worst relative residual {eq.worst_residual:.1e} in the "
                     f"{eq.worst_term})")


def use(plant: Plant, choice: str | None = None, equations: ReducedEquations | None = None) -> str:
    """Choose, as :func:`select` does, the plant `plant`'s forward dynamics integrates with from now on;
    returns the line saying which and why."""
    plant.reduced, line = select(plant, choice, equations)
    return line


def _acceleration_function(terms, forces: ForceMap):
    """θ''(t1, t2, w1, w2, u1, u2): M̄ θ'' = u + g - c + friction and passive moments, 2×2 in closed form."""
    def acceleration(t1: float, t2: float, w1: float, w2: float, u1: float, u2: float) -> tuple[float, float]:
        m11, m12, m22, c1, c2, g1, g2 = terms(t1, t2, w1, w2)
        r1, r2 = u1 + g1 - c1, u2 + g2 - c2
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    def with_forces(t1: float, t2: float, w1: float, w2: float, u1: float, u2: float) -> tuple[float, float]:
        f1, f2 = forces(t1, t2, w1, w2)
        return acceleration(t1, t2, w1, w2, u1 + f1, u2 + f2)

    return with_forces if forces else acceleration  # the elements are fixed (a retune changes their values)


def reduced_forward(reduced: ReducedPlant, times: np.ndarray, loads: dict[str, np.ndarray], q0: np.ndarray,
                    v0: np.ndarray, max_step: float = 1e-3,
                    controller: Callable[[float, np.ndarray, np.ndarray], dict[str, float]] | None = None) -> Motion:
    """:func:`~armrobot.plant.dynamics.forward_dynamics` on the reduced plant (same arguments and
    result): loads linear between samples, equal RK4 steps of at most `max_step` (s), a
    `controller` sampled at the start of every step and held; the motion at the sample times
    from cubic Hermite interpolation of the steps, mapped to the full coordinates."""
    times = np.asarray(times, dtype=float)
    check_loads(times, loads)
    span = float(times[-1] - times[0])
    steps = equal_steps(span, max_step)
    h = span / steps
    grid = times[0] + h * np.arange(steps + 1)
    ends = _reduced_series(reduced, loads, times, grid)              # loads at the step boundaries
    middles = _reduced_series(reduced, loads, times, grid[:-1] + h / 2)
    X = np.empty((steps + 1, 4))
    x = X[0] = reduced.reduced_state(q0, v0)
    for k in range(steps):
        held = (0.0, 0.0)
        if controller is not None:
            held = reduced.reduced_loads(controller(float(grid[k]), *reduced.full_state(x)))
        u0, um, u1 = ((float(u[0]) + held[0], float(u[1]) + held[1]) for u in (ends[k], middles[k], ends[k + 1]))
        try:
            x = reduced.rk4_step(x, h, u0, um, u1)
        except (ArithmeticError, ValueError):  # math's overflow or domain error, a zero determinant: diverged
            X[k + 1:] = np.nan
            break
        X[k + 1] = x
    Q, V = reduced.equations.coordinates_at(X[:, :2]), reduced.equations.rates_at(X[:, 2:])
    reduced.plant.recorded = (np.column_stack([grid - grid[0], Q]), np.column_stack([grid - grid[0], V]))
    check_trajectory(reduced.plant, grid, Q, "forward dynamics")  # the full plant's words: coordinate, value, time
    spline = CubicHermiteSpline(grid, X[:, :2], X[:, 2:], axis=0)
    theta, w = spline(times), spline.derivative()(times)
    q, v = reduced.equations.coordinates_at(theta), reduced.equations.rates_at(w)
    return Motion(times, q, v)


def _reduced_series(reduced: ReducedPlant, loads: dict[str, np.ndarray], times: np.ndarray,
                    at: np.ndarray) -> np.ndarray:
    """Reduced actuator loads (N·m), shape (len(at), 2), of load samples interpolated linearly at `at`."""
    out = np.zeros((at.size, 2))
    for name, u in loads.items():
        out += np.outer(np.interp(at, times, np.asarray(u, dtype=float)), reduced.reduced_loads({name: 1.0}))
    return out


class ReducedStepper:
    """The reduced plant behind the interface of the stepping plant (:mod:`armrobot.plant.stepping`):
    full states in and out, loads held between steps, RK4 steps of at most `max_step` (s).

    Outputs that need the full model are evaluated on the full plant at the current state,
    when asked for: :meth:`output_positions`, :meth:`weld_wrench`. A step that would take a
    coordinate out of its documented range (towards a dead centre) is refused, as the full
    plant's forward dynamics refuses it, and the state stays where it was.
    """

    def __init__(self, reduced: ReducedPlant, max_step: float = 1e-3):
        self.reduced, self.plant, self.description = reduced, reduced.plant, reduced.plant.description
        self.max_step = float(max_step)
        self.frictions = {f.name: f for f in self.description.frictions}
        self.time = 0.0
        self.x: State | None = None
        self._loads: dict[str, float] = {}
        self._u = (0.0, 0.0)
        self._stepping: SteppingPlant | None = None  # the full model's evaluator of the weld wrench
        # the ranged coordinates that move, as q_i = c0 + s1 θ1 + s2 θ2 (plain floats: checked every step);
        # public: the FMU binary's native kernel checks the same bounds
        eq = reduced.equations
        offset = eq.offsets()
        self.range_checks: list[tuple[int, float, float, float, float, float]] = [
            (i, c.range[0] - 1e-9, c.range[1] + 1e-9, float(offset[i]), *map(float, eq.S[i]))
            for i, c in enumerate(self.plant.coordinates) if c.range is not None and not c.locked and any(eq.S[i])]

    def set_state(self, q: np.ndarray, v: np.ndarray, time: float = 0.0, a: np.ndarray | None = None) -> None:
        """Start from the full state (q, q') at `time` (s); accelerations `a` are implied by the state."""
        self.x, self.time = self.reduced.reduced_state(q, v), float(time)

    def state(self, accelerations: bool = False) -> tuple[np.ndarray, ...]:
        """The current full coordinates (rad, m) and rates through the exact kinematic map, and with
        `accelerations` q'' = S θ'' under the loads set."""
        x = self._require_state()
        q, v = self.reduced.full_state(x)
        if not accelerations:
            return q, v
        return q, v, self.reduced.equations.rates_at(np.array(self.reduced.acceleration(*x, *self._u)))

    def set_loads(self, loads: dict[str, float]) -> None:
        """Actuator loads (N·m or N) by actuator name, held until changed; unnamed ones are zero."""
        self._u = self.reduced.reduced_loads(loads)
        self._loads = {k: float(v) for k, v in loads.items()}

    def set_friction(self, name: str, viscous: float, coulomb: float) -> None:
        """Retune friction element `name` (N·m·s/rad, N·m)."""
        self.reduced.forces.retune(name, viscous=viscous, coulomb=coulomb)
        if self._stepping is not None:
            self._stepping.set_friction(name, viscous, coulomb)

    def step(self, h: float) -> None:
        """One RK4 step of `h` (s) under the loads set."""
        self._commit(self.reduced.rk4_step(self._require_state(), h, self._u, self._u, self._u), h)

    def advance(self, duration: float, steps: int | None = None) -> None:
        """Integrate `duration` (s) with the loads held, in `steps` equal steps (default: the fewest
        of at most :attr:`max_step`)."""
        step = duration / steps if steps else self.max_step
        self._commit(self.reduced.advance(self._require_state(), duration, self._u, step), duration)

    def restart(self, before: dict[str, float] | None = None) -> None:
        """Nothing to do: RK4 carries no accelerations from step to step (the stepping plant's
        counterpart, with the same signature, recomputes them after a jump of the held inputs)."""

    def memory(self) -> None:
        """Nothing besides the state: RK4's next steps depend on θ, θ' and the loads only (the
        stepping plant's counterpart returns its acceleration map)."""
        return None

    def set_memory(self, memory: dict | None) -> None:
        """Nothing to take back (see :meth:`memory`)."""

    def _commit(self, x: State, duration: float) -> None:
        t1, t2 = x[0], x[1]
        for i, low, high, c0, s1, s2 in self.range_checks:
            q = c0 + s1 * t1 + s2 * t2
            if not low <= q <= high:
                c = self.plant.coordinates[i]
                scale, unit = shown_in(c)
                raise ArmrobotError(f"{self.description.label}: forward dynamics: coordinate {c.name!r} = "
                                    f"{q * scale:.4g}{unit} at t = {self.time + duration:.6g} s is outside its range "
                                    f"[{c.range[0] * scale:.4g}, {c.range[1] * scale:.4g}] (towards a dead centre?)")
        self.x, self.time = x, self.time + duration

    def output_positions(self) -> dict[str, float]:
        """Position outputs (m) of the full model at the current state."""
        return self.plant.output_positions(self.state()[0])

    def weld_wrench(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and moment (N·m, about frame_a's origin) that weld `name` exerts on its body_a, in
        ground: the full model's DAE multipliers at the current state under the loads set, on the
        stepping plant's system (built on first use, never stepped)."""
        evaluator = self._evaluator()
        q, v, a = self.state(accelerations=True)
        evaluator.set_loads(self._loads)
        evaluator.set_state(q, v, self.time, a)
        return evaluator.weld_wrench(name)

    def _evaluator(self) -> SteppingPlant:
        if self._stepping is None:
            self._stepping = SteppingPlant(self.plant, self.max_step)
            for f in self.description.frictions:  # the values retuned since
                e = self.reduced.forces.elements[f.name]
                self._stepping.set_friction(f.name, e.viscous, e.coulomb)
        return self._stepping

    def _require_state(self) -> State:
        if self.x is None:
            raise ArmrobotError(f"{self.description.label}: the reduced plant has no state (set_state first)")
        return self.x

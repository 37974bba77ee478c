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

from armrobot.errors import ArmrobotError

from .dynamics import MixedResult, Motion, check_loads, check_ranges, check_trajectory, equal_steps, prescribed_series
from .hermite import hermite
from .motion import DEFAULT_CUTOFF_HZ
from .reduced import ForceMap, NotReducible, ReducedEquations, _terms_function, derive
from .stepping import SteppingPlant
from .system import Plant, shown_in

State = tuple[float, float, float, float]  # θ1, θ2 (rad), θ1', θ2' (rad/s)
PLANTS = ("reduced", "full")


class StepRefused(ArmrobotError):
    """A step the reduced plant refuses (a state not finite, a coordinate out of its range) and
    the time (s) of the internal step at which it happened; nothing changed."""

    def __init__(self, message: str, time: float):
        super().__init__(message)
        self.time = time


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
        # the ranged coordinates that move, as q_i = c0 + s1 θ1 + s2 θ2 (plain floats: checked every step);
        # the C plant checks the same bounds
        offset = equations.offsets()
        self.range_checks: list[tuple[int, float, float, float, float, float]] = [
            (i, c.range[0] - 1e-9, c.range[1] + 1e-9, float(offset[i]), *map(float, equations.S[i]))
            for i, c in enumerate(plant.coordinates) if c.range is not None and not c.locked and any(equations.S[i])]
        self._native = None  # (its force elements, the C plant) once built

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
                 u1: tuple[float, float], acc=None) -> State:
        """One RK4 step of length h (s) with the reduced loads at its start, middle and end (`acc`:
        the acceleration function, by default this plant's)."""
        acc = acc or self._acceleration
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

    def advance(self, x: State, span: float, loads: tuple[float, float], max_step: float, time: float = 0.0,
                checks: list[tuple] | None = None) -> State:
        """Integrate over `span` (s) from `time` with constant reduced loads, in equal steps of at most
        `max_step`; every internal step's state is checked as :meth:`check` does (StepRefused)."""
        steps = equal_steps(span, max_step)
        h = span / steps
        for k in range(steps):
            try:
                x = self.rk4_step(x, h, loads, loads, loads)
            except (OverflowError, ValueError, ZeroDivisionError):  # math raises where C gets inf or NaN
                x = self.ieee_step(x, h, loads)
            self.check(x, time + (k + 1) * h, checks or ())
        return x

    def ieee_step(self, x: State, h: float, u0: tuple[float, float], um: tuple[float, float] | None = None,
                  u1: tuple[float, float] | None = None) -> State:
        """:meth:`rk4_step` (the loads held unless `um`, `u1` are given) in IEEE arithmetic, as C
        computes it: where math's functions raise, numpy's give inf or NaN, which :meth:`check` names."""
        import numpy as np

        terms = _terms_function(self.equations, np.cos, np.sin)
        with np.errstate(all="ignore"):
            acc = _acceleration_function(terms, self.forces, ieee=True)
            return tuple(float(v) for v in self.rk4_step(tuple(map(np.float64, x)), h, u0, um or u0, u1 or u0, acc))

    def check(self, x: State, time: float, checks) -> None:
        """Raise StepRefused naming the first component of `x` that is not finite, else the first
        coordinate of `checks` (ReducedStepper.range_checks) outside its range, at `time` (s); the
        order and the messages of the C plant's check."""
        for i, value in enumerate(x):
            if not math.isfinite(value):
                name = self.equations.coordinates[i % 2]
                raise StepRefused(f"{self.plant.description.label}: forward dynamics: "
                                  f"{'the rate of ' if i >= 2 else ''}coordinate {name!r} = {value!r} at t = "
                                  f"{time:.6g} s is not finite (the reduced plant diverged)", time)
        t1, t2 = x[0], x[1]
        for i, low, high, c0, s1, s2 in checks:
            q = c0 + s1 * t1 + s2 * t2
            if not low <= q <= high:
                c = self.plant.coordinates[i]
                scale, unit = shown_in(c)
                raise StepRefused(f"{self.plant.description.label}: forward dynamics: coordinate {c.name!r} = "
                                  f"{q * scale:.4g}{unit} at t = {time:.6g} s is outside its range "
                                  f"[{c.range[0] * scale:.4g}, {c.range[1] * scale:.4g}] (towards a dead centre?)",
                                  time)

    def forward(self, times: np.ndarray, loads: dict[str, np.ndarray], q0: np.ndarray, v0: np.ndarray,
                max_step: float = 1e-3, controller=None, progress=None) -> Motion:
        """:func:`reduced_forward` of this plant (what forward dynamics calls once it is chosen)."""
        return reduced_forward(self, times, loads, q0, v0, max_step, controller, progress=progress)

    def mixed(self, times: np.ndarray, values: dict[str, np.ndarray], rates=None, accelerations=None, loads=None,
              cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> MixedResult | None:
        """:func:`reduced_mixed` of this plant (what mixed dynamics calls once it is chosen)."""
        return reduced_mixed(self, times, values, rates, accelerations, loads, cutoff_hz)

    def native(self):
        """This plant's C implementation (:class:`~armrobot.plant.c_plant.CPlant`), built again when
        its force elements were retuned; None where armrobot was installed without it."""
        from . import c_plant

        elements = tuple(self.forces.elements.values())
        if self._native is None or self._native[0] != elements:
            lib = c_plant.library()
            self._native = (elements, None if lib is None else c_plant.CPlant(ReducedStepper(self), lib))
        return self._native[1]

    def refusal(self, outcome) -> StepRefused:
        """The StepRefused of a C step's `outcome` (:class:`~armrobot.plant.c_plant.StepOutcome`), the
        message :meth:`check` gives for the same state."""
        from .c_plant import STEP_DIVERGED

        if outcome.kind == STEP_DIVERGED:
            x = [0.0] * 4
            x[outcome.index] = outcome.value
            checks = ()
        else:
            i, low, high, c0, s1, s2 = self.range_checks[outcome.index]
            x = [outcome.value, 0.0, 0.0, 0.0]  # the check sees q = c0 + s1 θ1 + s2 θ2 = the value C found
            checks = [(i, low, high, 0.0, 1.0, 0.0)]
        try:
            self.check(tuple(x), outcome.time, checks)
        except StepRefused as refused:
            return refused
        raise AssertionError("a refused C step that passes the Python check")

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
    reduced = getattr(plant, "_reduced_or_why", None) if equations is None else None  # this plant's, kept
    if reduced is None:
        try:
            reduced = ReducedPlant(equations or derive(plant.description)[0], plant)
        except NotReducible as e:
            reduced = e
        plant._reduced_or_why = reduced
    if isinstance(reduced, NotReducible):
        if choice == "reduced":
            raise reduced
        return None, f"{label}: plant: full ({reduced})"
    eq = reduced.equations
    return reduced, (f"{label}: plant: reduced (exact; worst relative residual {eq.worst_residual:.1e} in the "
                     f"{eq.worst_term})")


def use(plant: Plant, choice: str | None = None, equations: ReducedEquations | None = None) -> str:
    """Choose, as :func:`select` does, the plant `plant`'s forward dynamics integrates with from now on;
    returns the line saying which and why."""
    plant.reduced, line = select(plant, choice, equations)
    return line


def _acceleration_function(terms, forces: ForceMap, ieee: bool = False):
    """θ''(t1, t2, w1, w2, u1, u2): M̄ θ'' = u + g - c + friction and passive moments, 2×2 in closed
    form; `ieee`: the forces in IEEE arithmetic (:meth:`ForceMap.ieee`)."""
    def acceleration(t1: float, t2: float, w1: float, w2: float, u1: float, u2: float) -> tuple[float, float]:
        m11, m12, m22, c1, c2, g1, g2 = terms(t1, t2, w1, w2)
        r1, r2 = u1 + g1 - c1, u2 + g2 - c2
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

    evaluate = forces.ieee if ieee else forces

    def with_forces(t1: float, t2: float, w1: float, w2: float, u1: float, u2: float) -> tuple[float, float]:
        f1, f2 = evaluate(t1, t2, w1, w2)
        return acceleration(t1, t2, w1, w2, u1 + f1, u2 + f2)

    return with_forces if forces else acceleration  # the elements are fixed (a retune changes their values)


def reduced_forward(reduced: ReducedPlant, times: np.ndarray, loads: dict[str, np.ndarray], q0: np.ndarray,
                    v0: np.ndarray, max_step: float = 1e-3,
                    controller: Callable[[float, np.ndarray, np.ndarray], dict[str, float]] | None = None,
                    native: bool = True, progress=None) -> Motion:
    """:func:`~armrobot.plant.dynamics.forward_dynamics` on the reduced plant (same arguments and
    result): loads linear between samples, equal RK4 steps of at most `max_step` (s), a
    `controller` sampled at the start of every step and held; the motion at the sample times
    from cubic Hermite interpolation of the steps, mapped to the full coordinates. Every step is
    checked: the first whose state leaves a coordinate's range (or is not finite) is refused,
    naming the coordinate, its value and the step's time (StepRefused). The steps run in C
    (:mod:`armrobot.plant.c_plant`); `native` False runs them in Python, the reference.
    `progress(done, total)` hears of the steps taken one by one (with a controller, or in Python)."""
    times = np.asarray(times, dtype=float)
    check_loads(times, loads)
    span = float(times[-1] - times[0])
    steps = equal_steps(span, max_step)
    h = span / steps
    grid = times[0] + h * np.arange(steps + 1)
    ends = _reduced_series(reduced, loads, times, grid)              # loads at the step boundaries
    middles = _reduced_series(reduced, loads, times, grid[:-1] + h / 2)
    c = reduced.native() if native else None
    x0 = reduced.reduced_state(q0, v0)
    X = np.empty((steps + 1, 4))
    X[0] = x0
    if c is not None and controller is None:
        X, outcome = c.forward(x0, h, float(grid[0]), ends, middles)
        if outcome.kind:  # the steps up to the refused one, said as the full plant says it
            _refuse(reduced, grid, X[: int(outcome.steps) + 2], outcome)
    else:
        x = x0
        for k in range(steps):
            held = (0.0, 0.0)
            if controller is not None:
                held = reduced.reduced_loads(controller(float(grid[k]), *reduced.full_state(x)))
            u0, um, u1 = ((float(u[0]) + held[0], float(u[1]) + held[1]) for u in (ends[k], middles[k], ends[k + 1]))
            if progress is not None:
                progress(k, steps)
            if c is not None:  # one step in C
                step, outcome = c.forward(x, h, float(grid[k]), np.array([u0, u1]), np.array([um]))
                X[k + 1] = step[1]
                if outcome.kind:
                    _refuse(reduced, grid, X[: k + 2], outcome)
                x = tuple(step[1])
                continue
            try:
                x = reduced.rk4_step(x, h, u0, um, u1)
            except (ArithmeticError, ValueError):  # math raises where C gets inf or NaN
                x = reduced.ieee_step(x, h, u0, um, u1)
            X[k + 1] = x
            try:
                reduced.check(x, float(grid[0]) + (k + 1) * h, reduced.range_checks)
            except StepRefused as refused:
                _refuse(reduced, grid, X[: k + 2], refused)
    if np.array_equal(times, grid):  # the samples are the steps' ends (1 kHz samples, 1 ms steps): the states
        theta, w = X[:, :2], X[:, 2:]
    else:
        theta, w = hermite(grid, X[:, :2], X[:, 2:], times)
    eq = reduced.equations
    reduced.plant.recorded = lambda: (np.column_stack([grid - grid[0], eq.coordinates_at(X[:, :2])]),
                                      np.column_stack([grid - grid[0], eq.rates_at(X[:, 2:])]))
    return Motion(times, eq.coordinates_at(theta), eq.rates_at(w))


def _refuse(reduced: ReducedPlant, grid: np.ndarray, X: np.ndarray, why) -> None:
    """Raise for a run refused at its last step in X (the states from the start): the first
    coordinate out of its range or not finite, its value, the step and its time, in the words every
    in-process route uses (:func:`~armrobot.plant.dynamics.check_trajectory`); `why` (a C step's
    outcome or a StepRefused) if that finds nothing the check found."""
    q = reduced.equations.coordinates_at(X[:, :2])
    q[~np.isfinite(X[:, :2]).all(axis=1)] = np.nan  # a diverged state is not finite anywhere
    check_trajectory(reduced.plant, grid[: len(X)], q, "forward dynamics")
    raise why if isinstance(why, StepRefused) else reduced.refusal(why)


def reduced_mixed(reduced: ReducedPlant, times: np.ndarray, values: dict[str, np.ndarray],
                  rates: dict[str, np.ndarray] | None = None, accelerations: dict[str, np.ndarray] | None = None,
                  loads: dict[str, np.ndarray] | None = None, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> MixedResult | None:
    """:func:`~armrobot.plant.dynamics.mixed_dynamics` on the reduced plant, in closed form for all
    samples at once: the prescribed coordinates (two whose rates determine θ') give θ, θ', θ''
    through the exact map, the C plant the loads they need, M̄ θ'' + c - g - the force elements and
    the applied loads, and with the arm's weld its wrench and what acts at each of the arm's joints
    (its tree's inverse dynamics). None when it cannot (no C plant, other prescribed coordinates):
    the full plant's route then runs."""
    c = reduced.native()
    eq = reduced.equations
    names = list(values)
    if c is None or len(names) != 2 or any(n not in eq.names for n in names):
        return None
    rows = np.array([eq.S[eq.names.index(n)] for n in names], dtype=float)  # the prescribed rates per unit θ'
    if abs(np.linalg.det(rows)) < 1e-9:
        return None
    P, Pd, Pdd = prescribed_series(reduced.plant, times, values, rates, accelerations, cutoff_hz)
    if set(names) == set(eq.coordinates):  # θ itself: exactly, no arithmetic
        order = [names.index(n) for n in eq.coordinates]
        theta, w, acc = P[:, order], Pd[:, order], Pdd[:, order]
        inverse = rows.T  # a permutation, its own inverse's transpose
    else:
        inverse = np.linalg.inv(rows)
        offsets = eq.offsets()[[eq.names.index(n) for n in names]]
        theta, w, acc = (P - offsets) @ inverse.T, Pd @ inverse.T, Pdd @ inverse.T
    q, v, a = eq.coordinates_at(theta), eq.rates_at(w), eq.rates_at(acc)
    check_ranges(reduced.plant, times, q, "prescribed motion")
    given = {k: np.asarray(u, dtype=float) for k, u in (loads or {}).items()}
    applied = None
    if given:
        applied = np.zeros((times.size, len(c.actuators)))
        for k, actuator in enumerate(c.actuators):
            if actuator in given:
                applied[:, k] = given[actuator]
    out = c.inverse(np.column_stack([theta, w]), acc, applied)
    welds = joints = None
    if c.has_wrench:
        from .c_plant import WELD

        welds = {WELD: (out["wrench"][:, :3], out["wrench"][:, 3:], out["frame"])}
        joints = dict(zip(c.joints, out["joints"].T))
    return MixedResult(Motion(times, q, v, a), names, out["u"] @ inverse, given, None, welds, joints)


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
        self.range_checks = reduced.range_checks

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
        x = self.reduced.rk4_step(self._require_state(), h, self._u, self._u, self._u)
        self.reduced.check(x, self.time + h, self.range_checks)
        self.x, self.time = x, self.time + h

    def advance(self, duration: float, steps: int | None = None) -> None:
        """Integrate `duration` (s) with the loads held, in `steps` equal steps (default: the fewest
        of at most :attr:`max_step`), each checked (StepRefused: the state stays where it was)."""
        step = duration / steps if steps else self.max_step
        x = self.reduced.advance(self._require_state(), duration, self._u, step, self.time, self.range_checks)
        self.x, self.time = x, self.time + duration

    def set_reduced_state(self, x: State, time: float) -> None:
        """Start from the reduced state x = (θ1, θ2, θ1', θ2') at `time` (s)."""
        self.x, self.time = tuple(map(float, x)), float(time)

    def restart(self, before: dict[str, float] | None = None) -> None:
        """Nothing to do: RK4 carries no accelerations from step to step (the stepping plant's
        counterpart, with the same signature, recomputes them after a jump of the held inputs)."""

    def memory(self) -> None:
        """Nothing besides the state: RK4's next steps depend on θ, θ' and the loads only (the
        stepping plant's counterpart returns its acceleration map)."""
        return None

    def set_memory(self, memory: dict | None) -> None:
        """Nothing to take back (see :meth:`memory`)."""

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

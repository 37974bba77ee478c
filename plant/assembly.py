"""Assembly: find the coordinates that close every loop, given the independent ones.

Gauss–Newton on the dependent coordinates with a backtracking line search; the
tolerance (m, rad) comes from the description. The loop constraints are evaluated on a
fast system of the same description (:class:`~armrobot.plant.stepping.LoopConstraints`). On failure the error names the
constraint row with the largest residual. Velocity and acceleration levels
follow from the constraint Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armrobot.errors import AssemblyError
from armrobot.models.sensors import angle_value

from .stepping import LoopConstraints, convective_term
from .system import Plant, shown_in


def loop_constraints(plant: Plant) -> LoopConstraints:
    """The plant's loop constraints on a fast system (built once per plant and kept)."""
    loops = getattr(plant, "_loops", None)
    if loops is None:
        loops = plant._loops = LoopConstraints(plant)
    return loops


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A x = b: LU when A is square and regular (the usual case: the audit refuses redundant
    constraints), else least squares; LU is several times cheaper for these small systems."""
    if A.shape[0] == A.shape[1]:
        try:
            return np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            pass
    return np.linalg.lstsq(A, b, rcond=None)[0]


@dataclass
class AssemblyReport:
    """What an assembly did: iterations, final residual (m or rad) and its worst constraint row."""

    converged: bool
    iterations: int
    residual: float
    worst_row: str
    tolerance: float
    history: list[float] = field(default_factory=list)
    attempts: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """One line for the user."""
        state = "converged" if self.converged else "did not converge"
        tried = f"; after {len(self.attempts) - 1} retry(ies): {'; '.join(self.attempts)}" if len(self.attempts) > 1 else ""
        return (f"assembly {state} in {self.iterations} iteration(s): max residual {self.residual:.2e} "
                f"(tolerance {self.tolerance:.0e}) at {self.worst_row}{tried}")


class Assembler:
    """Assembly of one plant with a fixed choice of prescribed coordinates."""

    def __init__(self, plant: Plant, prescribed: list[str] | tuple[str, ...]):
        self.plant = plant
        unknown = [n for n in prescribed if n not in plant.index]
        if unknown:
            raise AssemblyError(f"{plant.description.label}: unknown coordinate(s) {unknown}")
        self.prescribed = np.array([plant.index[n] for n in prescribed], dtype=int)
        fixed = set(self.prescribed) | set(plant.locked)
        self.free = np.array([i for i in range(plant.n) if i not in fixed], dtype=int)
        self.loops = loop_constraints(plant)
        self.rows = np.arange(len(self.loops.rows))  # the loop rows; locked coordinates are constants
        self.tolerance = plant.description.assembly_tolerance
        self.welds = [c.name for c in plant.description.constraints if c.type == "weld"]

    def _residual(self, q: np.ndarray) -> np.ndarray:
        return self.loops.residual(q)

    def _report(self, q: np.ndarray, it: int, history: list[float]) -> AssemblyReport:
        r = self._residual(q)
        worst = int(np.argmax(np.abs(r))) if r.size else 0
        name = self.loops.rows[worst].name if r.size else "-"
        res = float(np.abs(r).max()) if r.size else 0.0
        return AssemblyReport(res <= self.tolerance, it, res, name, self.tolerance, history)

    def positions(self, values: np.ndarray, guess: np.ndarray | None = None,
                  max_iterations: int = 50) -> tuple[np.ndarray, AssemblyReport]:
        """Coordinates (rad, m) with the prescribed ones at `values`, every loop closed.

        Newton starts at `guess`; without one, at the description's defaults
        and along a continuation path (steps of at most 0.1 in the prescribed
        coordinates), which keeps every loop on the branch the defaults lie on.
        A weld may also close with the right position and a wrong orientation
        (the study's local minimum, its Fig. 8): its orientation is checked, and
        and so are the coordinate ranges; on a defect (or a failure) the assembly
        is retried from the result
        clamped to the coordinate ranges, then by continuation from the neutral
        pose. The report lists what was tried.
        """
        values = np.asarray(values, dtype=float)
        attempts: list[str] = []
        last = None if guess is None else np.array(guess, dtype=float)
        plan = ([("initial guess", "guess")] if guess is not None else []) + [
            ("clamped to the coordinate ranges", "clamp"), ("continuation from the neutral pose", "continue")]
        for label, how in plan:
            if how == "clamp" and last is None:
                continue
            try:
                if how == "continue":
                    q, report = self._continuation(values, max_iterations)
                else:
                    q, report = self._newton(values, last if how == "guess" else self._clamp(last), max_iterations)
            except AssemblyError as e:
                attempts.append(f"{label}: {e}")
                continue
            defect = self._defect(q)
            last = q
            if defect is None:
                report.attempts = attempts + [f"{label}: ok"]
                return q, report
            attempts.append(f"{label}: converged with {defect}")
        raise AssemblyError(f"{self.plant.description.label}: cannot assemble; tried " + "; ".join(attempts))

    def _continuation(self, values: np.ndarray, max_iterations: int) -> tuple[np.ndarray, AssemblyReport]:
        q = self.plant.default_coordinates()
        start = q[self.prescribed].copy()
        steps = max(1, int(np.ceil(np.abs(values - start).max() / self.CONTINUATION_STEP))) if values.size else 1
        for k in range(1, steps + 1):
            q, report = self._newton(start + (values - start) * k / steps, q, max_iterations)
        return q, report

    def _clamp(self, q: np.ndarray) -> np.ndarray:
        out = q.copy()
        for i, c in enumerate(self.plant.coordinates):
            if c.range is not None:
                out[i] = np.clip(out[i], *c.range)
        return out

    def _defect(self, q: np.ndarray) -> str | None:
        """What is wrong with a converged assembly: a weld turned against itself, or a
        coordinate outside its range (e.g. a parallelogram folded onto its other branch)."""
        for name in self.welds:
            angle = self.loops.frame_errors(q, name)[1]
            if angle > self.ORIENTATION_TOLERANCE:
                return f"weld {name!r} turned by {angle:.3g} rad"
        values = dict(zip(self.plant.names, q))
        for check in self.plant.description.branch_checks:
            off = angle_value(check, values)
            off = float(np.arctan2(np.sin(off), np.cos(off)))
            if abs(off) > max(self.BRANCH_TOLERANCE, self.BRANCH_PER_METRE * self.tolerance):
                return f"branch check {check.name!r} off by {off:.3g} rad (a loop folded onto its other branch)"
        for i, c in enumerate(self.plant.coordinates):
            if c.range is not None and not c.range[0] - 1e-9 <= q[i] <= c.range[1] + 1e-9:
                scale, unit = shown_in(c)
                return (f"coordinate {c.name!r} = {q[i] * scale:.4g}{unit} outside its range "
                        f"[{c.range[0] * scale:.4g}, {c.range[1] * scale:.4g}]")
        return None

    ORIENTATION_TOLERANCE = 1e-8  # rad; a converged weld is ~1e-12 off
    BRANCH_TOLERANCE = 1e-6  # rad
    # a loop closed to `tolerance` (m) leaves its angles off by up to tolerance / lever: 20 rad/m covers
    # levers down to 5 cm; a folded branch is off by twice its distance from the dead centre, at least
    # 2 deg (0.035 rad), above the 0.02 rad this allows at the loosest tolerance an FMU takes (1e-3 m)
    BRANCH_PER_METRE = 20.0
    CONTINUATION_STEP = 0.1

    def _newton(self, values: np.ndarray, q: np.ndarray, max_iterations: int) -> tuple[np.ndarray, AssemblyReport]:
        q = q.copy()
        q[self.prescribed] = values
        for i in self.plant.locked:
            q[i] = self.plant.coordinates[i].default
        r = self._residual(q)
        history = [float(np.abs(r).max()) if r.size else 0.0]
        it = 0
        while history[-1] > self.tolerance and it < max_iterations:
            it += 1
            J = self.loops.jacobian(q)[:, self.free]
            dq = solve(J, -r)
            step, norm = 1.0, np.linalg.norm(r)
            while True:  # backtracking: halve the step until the residual decreases
                trial = q.copy()
                trial[self.free] += step * dq
                r_trial = self._residual(trial)
                if np.linalg.norm(r_trial) < norm or step < 1e-3:
                    break
                step /= 2
            q, r = trial, r_trial
            history.append(float(np.abs(r).max()))
        report = self._report(q, it, history)
        if not report.converged:
            raise AssemblyError(f"{self.plant.description.label}: cannot assemble: constraint {report.worst_row} "
                                f"has residual {report.residual:.3g} after {it} iterations "
                                f"(tolerance {self.tolerance:.0e})")
        return q, report

    def velocities(self, q: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """Coordinate rates consistent with the loops, given the prescribed rates."""
        J = self.loops.jacobian(q)
        v = np.zeros(self.plant.n)
        v[self.prescribed] = rates
        v[self.free] = solve(J[:, self.free], -J[:, self.prescribed] @ rates)
        return v

    def accelerations(self, q: np.ndarray, v: np.ndarray, accelerations: np.ndarray) -> np.ndarray:
        """Coordinate accelerations consistent with the loops: C_q q'' = -(C_q q')_q q'."""
        J = self.loops.jacobian(q)  # before the convective term moves the state: kept from velocities()
        gamma = -self.convective_term(q, v)
        a = np.zeros(self.plant.n)
        a[self.prescribed] = accelerations
        a[self.free] = solve(J[:, self.free], gamma - J[:, self.prescribed] @ accelerations)
        return a

    def convective_term(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(C_q q')_q q' by a central difference of C_q q' (the constraints' velocity-level residual)
        along q' (step scaled to 1e-5 of a radian)."""
        return convective_term(self.loops.rate_residual, q, v, self.rows.size)

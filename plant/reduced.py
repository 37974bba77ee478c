"""The exact reduced plant of a 2-DOF parallel-axis linkage: derivation and equivalence check.

A closed-chain description with two independent coordinates θ = (θ1, θ2) has, on the
branch its defaults lie on, coordinates q = φ(θ) and rates q' = S θ'. Projecting the
full DAE  M q'' + C_qᵀ λ = f + B u  onto S removes the constraint forces (S spans the
null space of C_q):

    M̄(θ) θ'' + c(θ, θ') = g(θ) + Sᵀ (B u + friction + passive moments),   M̄ = Sᵀ M S.

For the linkages this project models (parallelograms, coaxial joints) φ is affine, so S
is constant, and M̄ depends on one angle Δ = σ·θ only (σ a pair of -1, 0, 1) through

    M̄_ij(Δ) = a_ij + b_ij cos Δ + c_ij sin Δ,

the form of Kinarm's published 4-link equations of motion. The velocity-product terms
then follow from M̄ alone (Christoffel symbols of M̄(σ·θ)):

    c = M̄'(Δ) θ' (σ·θ') - ½ σ (θ'ᵀ M̄'(Δ) θ'),

and gravity is fitted in {1, cos θ1, sin θ1, cos θ2, sin θ2, cos Δ, sin Δ}. Friction and
passive moments are not fitted: they are evaluated at runtime on the coordinate they
belong to, q_j = φ_j(θ), q_j' = S_j θ', and enter as S_jᵀ m_j.

:func:`derive` samples the full model (the Exudyn plant and its assembly) over the
coordinate ranges, fits φ, M̄ and g, and checks the result at fresh random states against
the full model, term by term (kinematic map, mass matrix, velocity-product terms,
gravity, friction and passive moments). A description whose worst relative residual
exceeds the tolerance (1e-9) is refused with :class:`NotReducible`, naming the residual,
the term and the state.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from typing import Callable

import numpy as np

from armrobot.errors import ArmrobotError
from armrobot.models.description import ModelDescription
from armrobot.models.forces import JointFriction, PassiveMoment

from .assembly import Assembler
from .system import Plant

TOLERANCE = 1e-9
SIGMAS = ((-1, 1), (1, 1), (0, 1), (1, 0))  # candidate angle combinations Δ = σ·θ
FIT_SAMPLES, CHECK_SAMPLES = 24, 24
RANGE_MARGIN = 0.03   # fraction of a coordinate's range kept clear at each end when sampling
CHECK_SPEED = 2.0     # rad/s: rates of the check states are uniform in ±CHECK_SPEED
SAMPLING_TOLERANCE = 1e-13  # assembly tolerance (m, rad) of the sampled states
NOISE = 1e-12  # a fitted coefficient below NOISE × the largest of its kind is rounding noise: zero


class NotReducible(ArmrobotError):
    """The description has no exact reduced plant of the supported form; `report` says why."""

    def __init__(self, message: str, report: "EquivalenceReport | None" = None):
        super().__init__(message)
        self.report = report


@dataclass
class TermResidual:
    """Worst relative residual of one term of the equations and the state it occurred at."""

    term: str
    residual: float
    state: dict[str, float] = field(default_factory=dict)

    def describe(self) -> str:
        """'term: residual at name = value, ...' (rad, rad/s)."""
        where = ", ".join(f"{k} = {v:.6g}" for k, v in self.state.items())
        return f"{self.term}: relative residual {self.residual:.2e} at {where}"


@dataclass
class EquivalenceReport:
    """The check of reduced against full equations at fresh random states."""

    model: str
    terms: list[TermResidual]
    tolerance: float = TOLERANCE
    states: int = 0

    @property
    def worst(self) -> TermResidual:
        """The term with the largest residual (one that is not a number first)."""
        return max(self.terms, key=lambda t: math.inf if math.isnan(t.residual) else t.residual)

    @property
    def passed(self) -> bool:
        """True when every term is within the tolerance (NaN fails)."""
        return all(t.residual <= self.tolerance for t in self.terms)

    def summary(self) -> str:
        """One line: passed or refused, with the worst term."""
        verdict = "exact" if self.passed else "refused"
        return (f"{self.model}: reduced plant {verdict} (tolerance {self.tolerance:.0e}, {self.states} fresh "
                f"states); worst {self.worst.describe()}")


@dataclass(frozen=True)
class ReducedEquations:
    """Coefficients of the reduced equations in the two independent coordinates (SI units).

    q = q_ref + S (θ - θ_ref); M̄_ij = mass[k] · (1, cos Δ, sin Δ) for k = 11, 12, 22;
    g_i = gravity[i] · (1, cos θ1, sin θ1, cos θ2, sin θ2, cos Δ, sin Δ); Δ = σ·θ.
    """

    model: str
    coordinates: tuple[str, str]
    theta_ref: tuple[float, float]
    names: tuple[str, ...]
    q_ref: tuple[float, ...]
    S: tuple[tuple[float, float], ...]
    sigma: tuple[int, int]
    mass: tuple[tuple[float, float, float], ...]     # rows M11, M12, M22 (kg·m²)
    gravity: tuple[tuple[float, ...], tuple[float, ...]]  # N·m
    worst_residual: float = math.nan
    worst_term: str = ""

    def __post_init__(self):
        # terms(t1, t2, w1, w2) -> (M̄11, M̄12, M̄22, c1, c2, g1, g2): the one implementation of the
        # reduced terms, a closure over plain floats (called 4 times per RK4 step)
        object.__setattr__(self, "terms", _terms_function(self))
        # the map as arrays, built once (it is applied at every communication point)
        S = np.array(self.S, dtype=float).reshape(len(self.names), 2)
        object.__setattr__(self, "_map", (np.asarray(self.q_ref, dtype=float) - S @ np.asarray(self.theta_ref), S.T,
                                          [self.names.index(c) for c in self.coordinates]))

    def offsets(self) -> np.ndarray:
        """q_ref − S θ_ref (rad, m): the full coordinates as offsets + S θ (one array per call)."""
        return self._map[0].copy()

    def coordinates_at(self, theta: np.ndarray) -> np.ndarray:
        """Full coordinates (rad, m) at θ; θ may be (2,) or (samples, 2). The independent
        coordinates are θ itself, bit for bit (a state round trip is exact)."""
        offset, ST, independent = self._map
        theta = np.asarray(theta, dtype=float)
        # elementwise, not a matrix product: BLAS may fuse multiply-adds, and the FMU binary's
        # native kernel evaluates the same map as (offset + s1 θ1) + s2 θ2, bit for bit
        q = theta[..., :1] * ST[0]
        q += offset  # (offset + s1 θ1) + s2 θ2, in place: no temporaries of samples × coordinates
        q += theta[..., 1:] * ST[1]
        q[..., independent] = theta
        return q

    def rates_at(self, w: np.ndarray) -> np.ndarray:
        """Full coordinate rates at θ' (rad/s); (2,) or (samples, 2); θ' itself in the independent ones."""
        _, ST, independent = self._map
        w = np.asarray(w, dtype=float)
        v = w[..., :1] * ST[0]  # elementwise, as coordinates_at
        v += w[..., 1:] * ST[1]
        v[..., independent] = w
        return v

    def row(self, coordinate: str) -> tuple[float, float]:
        """S's row of a full coordinate: its rate per unit rate of θ1 and θ2."""
        return self.S[self.names.index(coordinate)]

    # -- serialisation -----------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON form (floats exact through json)."""
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "ReducedEquations":
        """Inverse of :meth:`to_dict`."""
        nested = {k: tuple(tuple(r) if isinstance(r, list) else r for r in v) if isinstance(v, list) else v
                  for k, v in d.items()}
        return ReducedEquations(**nested)

    def dumps(self) -> str:
        """JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict(), indent=1)


def _terms_function(eq: ReducedEquations, cos=math.cos, sin=math.sin) -> Callable[[float, float, float, float], tuple]:
    """(M̄11, M̄12, M̄22, c1, c2, g1, g2) (kg·m², N·m) at θ = (t1, t2) rad, θ' = (w1, w2) rad/s;
    `cos` and `sin` may be numpy's, which give NaN where math's raise (IEEE arithmetic, as C)."""
    s1, s2 = (float(x) for x in eq.sigma)
    (a11, b11, c11), (a12, b12, c12), (a22, b22, c22) = eq.mass
    (g10, g11, g12, g13, g14, g15, g16), (g20, g21, g22, g23, g24, g25, g26) = eq.gravity

    def terms(t1: float, t2: float, w1: float, w2: float) -> tuple:
        d = s1 * t1 + s2 * t2
        cd, sd = cos(d), sin(d)
        d11, d12, d22 = c11 * cd - b11 * sd, c12 * cd - b12 * sd, c22 * cd - b22 * sd  # dM̄/dΔ
        sw = s1 * w1 + s2 * w2
        half = 0.5 * (d11 * w1 * w1 + 2.0 * d12 * w1 * w2 + d22 * w2 * w2)
        ct1, st1, ct2, st2 = cos(t1), sin(t1), cos(t2), sin(t2)
        return (a11 + b11 * cd + c11 * sd, a12 + b12 * cd + c12 * sd, a22 + b22 * cd + c22 * sd,
                (d11 * w1 + d12 * w2) * sw - s1 * half, (d12 * w1 + d22 * w2) * sw - s2 * half,
                g10 + g11 * ct1 + g12 * st1 + g13 * ct2 + g14 * st2 + g15 * cd + g16 * sd,
                g20 + g21 * ct1 + g22 * st1 + g23 * ct2 + g24 * st2 + g25 * cd + g26 * sd)

    return terms


# -- sampling the full model -----------------------------------------------------------
@dataclass
class _Sampler:
    """The full model of a description, without and with its state-dependent forces."""

    description: ModelDescription
    bare: Plant      # no friction, no passive moments: gravity and velocity-product terms only
    loaded: Plant    # the description's own forces too
    assembler: Assembler
    theta_ref: np.ndarray
    q_ref: np.ndarray
    S_ref: np.ndarray

    @staticmethod
    def of(description: ModelDescription) -> "_Sampler":
        desc = replace(description, assembly_tolerance=min(description.assembly_tolerance, SAMPLING_TOLERANCE))
        bare = Plant(replace(desc, frictions=(), passive_moments=()))
        assembler = Assembler(bare, desc.independent_coordinates)
        theta_ref = bare.default_coordinates()[assembler.prescribed]
        q_ref, _ = assembler.positions(theta_ref)
        S_ref = _rate_map(assembler, q_ref)
        return _Sampler(description, bare, Plant(desc), assembler, theta_ref, q_ref, S_ref)

    def states(self, count: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
        """`count` assembled states (θ, q) inside every coordinate's range, on the reference branch."""
        box = self._box()
        out: list[tuple[np.ndarray, np.ndarray]] = []
        tries = 0
        while len(out) < count:
            tries += 1
            if tries > 200 * count:
                raise NotReducible(f"{self.description.label}: cannot sample {count} states inside the "
                                   f"coordinate ranges (found {len(out)} in {tries - 1} tries)")
            theta = rng.uniform(box[:, 0], box[:, 1])
            guess = self.q_ref + self.S_ref @ (theta - self.theta_ref)
            if not self._inside(guess):
                continue
            try:
                q, _ = self.assembler.positions(theta, guess)
            except ArmrobotError:
                continue
            if self._inside(q):
                out.append((theta, q))
        return out

    def _box(self) -> np.ndarray:
        """Sampling box of θ: the independent coordinates' ranges, else ±π about the reference."""
        rows = []
        for k, i in enumerate(self.assembler.prescribed):
            c = self.bare.coordinates[i]
            rows.append(c.range if c.range is not None else (self.theta_ref[k] - math.pi, self.theta_ref[k] + math.pi))
        return np.array(rows, dtype=float)

    def _inside(self, q: np.ndarray) -> bool:
        for i, c in enumerate(self.bare.coordinates):
            if c.range is not None and not c.locked:
                margin = RANGE_MARGIN * (c.range[1] - c.range[0])
                if not c.range[0] + margin <= q[i] <= c.range[1] - margin:
                    return False
        return True


def _rate_map(assembler: Assembler, q: np.ndarray) -> np.ndarray:
    """S at q: the loop-consistent coordinate rates per unit rate of each independent coordinate."""
    return np.column_stack([assembler.velocities(q, e) for e in np.eye(2)])


def _reduced_mass(plant: Plant, q: np.ndarray, S: np.ndarray) -> np.ndarray:
    return S.T @ plant.mass_matrix(q) @ S


def _delta_basis(theta: np.ndarray, sigma) -> np.ndarray:
    d = theta @ np.asarray(sigma, dtype=float)
    return np.column_stack([np.ones(len(d)), np.cos(d), np.sin(d)])


def _gravity_basis(theta: np.ndarray, sigma) -> np.ndarray:
    d = theta @ np.asarray(sigma, dtype=float)
    t1, t2 = theta[:, 0], theta[:, 1]
    return np.column_stack([np.ones(len(d)), np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2), np.cos(d), np.sin(d)])


# -- derivation ----------------------------------------------------------------------------
def _require_two_rotations(desc: ModelDescription) -> None:
    if desc.intended_dof != 2 or len(desc.independent_coordinates) != 2:
        raise NotReducible(f"{desc.label}: the reduced plant needs a 2-DOF description with two independent "
                           f"coordinates (DOF {desc.intended_dof}, independent {list(desc.independent_coordinates)})")
    for name in desc.independent_coordinates:
        if desc.coordinate(name).kind != "rotation":
            raise NotReducible(f"{desc.label}: independent coordinate {name!r} is not a rotation")


def _fit(sampler: _Sampler, samples: list[tuple[np.ndarray, np.ndarray]]) -> ReducedEquations:
    """Least-squares fit of φ (affine), M̄ (in the best Δ = σ·θ) and g over `samples`."""
    plant = sampler.bare
    theta = np.array([t for t, _ in samples])
    Q = np.array([q for _, q in samples])
    X = np.column_stack([np.ones(len(theta)), theta - sampler.theta_ref])
    coefficients = np.linalg.lstsq(X, Q, rcond=None)[0]
    q_ref, S = coefficients[0], coefficients[1:].T
    for i in plant.locked:  # a lock is exact: no rounding noise in its row
        q_ref[i], S[i] = plant.coordinates[i].default, 0.0
    rate_maps = [_rate_map(sampler.assembler, q) for _, q in samples]
    masses = np.array([_reduced_mass(plant, q, Sq) for (_, q), Sq in zip(samples, rate_maps)])
    entries = np.column_stack([masses[:, 0, 0], masses[:, 0, 1], masses[:, 1, 1]])
    gravity = np.array([Sq.T @ plant.generalized_forces(q, np.zeros(plant.n)) for (_, q), Sq in zip(samples, rate_maps)])
    best = None
    for sigma in SIGMAS:
        B = _delta_basis(theta, sigma)
        mass = np.linalg.lstsq(B, entries, rcond=None)[0].T
        misfit = float(np.abs(B @ mass.T - entries).max())
        if best is None or misfit < best[0]:
            best = (misfit, sigma, mass)
    _, sigma, mass = best
    G = np.linalg.lstsq(_gravity_basis(theta, sigma), gravity, rcond=None)[0].T
    # a coefficient at rounding level is a structural zero (e.g. gravity normal to the plane):
    # written as 0, not as the fit's noise, in the equations and the flat Modelica model
    scale = max(float(np.abs(mass).max()), float(np.abs(G).max()))
    mass, G = (np.where(np.abs(x) < NOISE * scale, 0.0, x) for x in (mass, G))
    S = np.where(np.abs(S) < NOISE, 0.0, S)  # rates per unit rate of θ: dimensionless, of order 1
    return ReducedEquations(
        model=sampler.description.label, coordinates=tuple(sampler.description.independent_coordinates),
        theta_ref=tuple(map(float, sampler.theta_ref)), names=tuple(plant.names), q_ref=tuple(map(float, q_ref)),
        S=tuple(tuple(map(float, r)) for r in S), sigma=tuple(sigma),
        mass=tuple(tuple(map(float, r)) for r in mass), gravity=tuple(tuple(map(float, r)) for r in G))


class ForceMap:
    """The description's friction and passive moments in reduced form: each element is
    evaluated on its own coordinate q_j = φ_j(θ), q_j' = S_j θ' and contributes S_jᵀ m_j."""

    def __init__(self, equations: ReducedEquations, description: ModelDescription):
        self._equations = equations
        self.elements = {m.name: m for m in description.passive_moments + description.frictions}
        self._compile()

    def _compile(self) -> None:
        self._terms = [(m.moment, offset, s1, s2) for m, _, offset, s1, s2 in self.records()]

    def records(self) -> list[tuple[PassiveMoment | JointFriction, int, float, float, float]]:
        """Each element with its coordinate's index and the map q_j = offset + s1 θ1 + s2 θ2 it is
        evaluated on, in evaluation order (what the FMU binary's native kernel evaluates too)."""
        return [(m, *self.map_of(m.coordinate)) for m in self.elements.values()]

    def map_of(self, coordinate: str) -> tuple[int, float, float, float]:
        """Coordinate `coordinate`'s index and its map q = offset + s1 θ1 + s2 θ2: (index, offset, s1, s2)."""
        eq, (t1, t2) = self._equations, self._equations.theta_ref
        i = eq.names.index(coordinate)
        s1, s2 = eq.S[i]
        return i, eq.q_ref[i] - s1 * t1 - s2 * t2, s1, s2

    def retune(self, name: str, **values: float) -> None:
        """Change parameters of element `name` (e.g. viscous=…, coulomb=… of a friction)."""
        if name not in self.elements:
            raise ArmrobotError(f"{self._equations.model}: no friction or passive moment named {name!r}")
        self.elements[name] = replace(self.elements[name], **{k: float(v) for k, v in values.items()})
        self._compile()

    def __bool__(self) -> bool:
        return bool(self._terms)

    def __call__(self, t1: float, t2: float, w1: float, w2: float) -> tuple[float, float]:
        """Reduced generalised force (N·m) at θ = (t1, t2) rad, θ' = (w1, w2) rad/s."""
        f1 = f2 = 0.0
        for moment, offset, s1, s2 in self._terms:
            m = moment(offset + s1 * t1 + s2 * t2, s1 * w1 + s2 * w2)
            f1, f2 = f1 + s1 * m, f2 + s2 * m
        return f1, f2

    def ieee(self, t1: float, t2: float, w1: float, w2: float) -> tuple[float, float]:
        """:meth:`__call__` in IEEE arithmetic (numpy's exp and tanh: inf and NaN instead of raising)."""
        f1 = f2 = 0.0
        for m, _, offset, s1, s2 in self.records():
            kind = {"exp": np.exp} if isinstance(m, PassiveMoment) else {"tanh": np.tanh}
            v = m.moment(offset + s1 * t1 + s2 * t2, s1 * w1 + s2 * w2, **kind)
            f1, f2 = f1 + s1 * v, f2 + s2 * v
        return f1, f2


@dataclass
class _Comparison:
    """Full and reduced values of every term at one check state."""

    state: dict[str, float]
    values: dict[str, tuple[np.ndarray, np.ndarray]]  # term -> (full, reduced)


def _compare(sampler: _Sampler, eq: ReducedEquations, theta: np.ndarray, q: np.ndarray,
             w: np.ndarray) -> _Comparison:
    bare, loaded, desc = sampler.bare, sampler.loaded, sampler.description
    S = _rate_map(sampler.assembler, q)
    v = S @ w
    zero = np.zeros(bare.n)
    m11, m12, m22, c1, c2, g1, g2 = eq.terms(*theta, *w)
    convective = sampler.assembler.accelerations(q, v, np.zeros(2))  # S' θ'
    M = bare.mass_matrix(q)
    f_v, f_0 = bare.generalized_forces(q, v), bare.generalized_forces(q, zero)
    values = {
        "kinematic map (coordinates)": (q, eq.coordinates_at(theta)),
        "kinematic map (rates)": (S, np.asarray(eq.S)),
        "mass matrix": (S.T @ M @ S, np.array([[m11, m12], [m12, m22]])),
        "velocity-product terms": (S.T @ (M @ convective) - S.T @ (f_v - f_0), np.array([c1, c2])),
        "gravity": (S.T @ f_0, np.array([g1, g2])),
    }
    if desc.frictions or desc.passive_moments:
        values["friction and passive moments"] = (S.T @ (loaded.generalized_forces(q, v) - f_v),
                                                  np.array(ForceMap(eq, desc)(*theta, *w)))
    names = eq.coordinates
    state = {**{n: float(t) for n, t in zip(names, theta)}, **{f"{n}'": float(x) for n, x in zip(names, w)}}
    return _Comparison(state, values)


def _relative_residuals(comparisons: list[_Comparison], sampler: _Sampler) -> list[TermResidual]:
    """Worst relative residual of each term: |full - reduced| over the term's largest full value.

    Terms that may vanish (gravity in a horizontal plane, the forces) are scaled by at
    least the torque of a unit acceleration, max |M̄| · 1 rad/s²; the coordinate map by at
    least 1 (rad or m).
    """
    inertia = max(float(np.abs(c.values["mass matrix"][0]).max()) for c in comparisons)
    floors = {"kinematic map (coordinates)": 1.0, "gravity": inertia, "friction and passive moments": inertia}
    out = []
    for term in comparisons[0].values:
        if term == "kinematic map (coordinates)":
            full = [c.values[term][0] - sampler.q_ref for c in comparisons]  # scale: the displacement
        else:
            full = [c.values[term][0] for c in comparisons]
        scale = max(floors.get(term, 0.0), max(float(np.abs(f).max()) for f in full))
        finite = all(np.all(np.isfinite(c.values[term][0])) and np.all(np.isfinite(c.values[term][1]))
                     for c in comparisons)
        # a term that is not a number anywhere (a body of no mass) fails: max() would pass over a NaN
        errors = [math.nan if not finite else
                  float(np.abs(c.values[term][0] - c.values[term][1]).max()) / scale if scale > 0 else 0.0
                  for c in comparisons]
        k = next((i for i, e in enumerate(errors) if math.isnan(e)), int(np.argmax(errors)))  # NaN is worst
        out.append(TermResidual(term, errors[k], comparisons[k].state))
    return out


def check(description: ModelDescription, equations: ReducedEquations, states: int = CHECK_SAMPLES,
          seed: int = 1, sampler: _Sampler | None = None) -> EquivalenceReport:
    """Compare `equations` with the full model of `description` at `states` fresh random states."""
    sampler = sampler or _Sampler.of(description)
    rng = np.random.default_rng(seed)
    comparisons = [_compare(sampler, equations, theta, q, rng.uniform(-CHECK_SPEED, CHECK_SPEED, 2))
                   for theta, q in sampler.states(states, rng)]
    return EquivalenceReport(description.label, _relative_residuals(comparisons, sampler), states=states)


_DERIVED: dict[str, tuple[ReducedEquations, EquivalenceReport]] = {}  # by description (JSON), this process
_DERIVED_MAX = 64


def derive(description: ModelDescription, samples: int = FIT_SAMPLES, checks: int = CHECK_SAMPLES,
           seed: int = 0) -> tuple[ReducedEquations, EquivalenceReport]:
    """The reduced equations of `description` and their check; raises NotReducible (with the
    report) when the check fails or the description is not a 2-DOF linkage. A description
    derived before in this process (same content, same arguments) is not derived again."""
    key = json.dumps([description.to_dict(), description.label, samples, checks, seed], sort_keys=True)
    if key not in _DERIVED:
        if len(_DERIVED) >= _DERIVED_MAX:
            _DERIVED.pop(next(iter(_DERIVED)))
        _DERIVED[key] = _derive(description, samples, checks, seed)
    return _DERIVED[key]


def _derive(description: ModelDescription, samples: int, checks: int, seed: int
            ) -> tuple[ReducedEquations, EquivalenceReport]:
    _require_two_rotations(description)
    sampler = _Sampler.of(description)
    states = sampler.states(samples, np.random.default_rng(seed))
    equations = _fit(sampler, states)
    if not np.all(np.isfinite(equations.mass)):  # no mass to move: the description's fault, said as the full plant says it
        from .dynamics import check_mass

        check_mass(sampler.loaded, states[0][1])
    report = check(description, equations, checks, seed + 1, sampler)
    if not report.passed:
        raise NotReducible(report.summary(), report)
    worst = report.worst
    return replace(equations, worst_residual=worst.residual, worst_term=worst.term), report

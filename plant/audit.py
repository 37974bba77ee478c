"""DOF audit: Grübler count, numerical DOF and redundant constraints, rule violations.

The numerical DOF is n − rank(C_q) of the assembled Exudyn system (locked
coordinates included as constraint rows); redundant constraints are rows − rank.
The rank uses singular values above 1e-9 of the largest. A robot coupled to an arm it
does not fit (axes or hand rest beyond the coupling's tolerances,
:meth:`armrobot.models.combine.CouplingReport.misfit`) still audits consistent —
its DOF are right — but the verdict says how far off it is and which lengths to fit.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from armrobot.errors import AssemblyError
from armrobot.models.combine import CouplingReport
from armrobot.models.description import ModelDescription
from armrobot.models.rules import GrublerCount, grubler, rule_violations

from .assembly import Assembler, AssemblyReport
from .system import Plant

RANK_TOLERANCE = 1e-9


@dataclass
class DofAudit:
    """Result of :func:`audit`."""

    description: ModelDescription
    grubler: GrublerCount
    coordinates: int
    constraint_rows: int
    numerical_dof: int | None
    redundant: int | None
    violations: list[str]
    assembly: AssemblyReport | None
    assembly_error: str | None = None

    @property
    def consistent(self) -> bool:
        """Declared, Grübler and numerical DOF agree, no redundancy, no rule violated."""
        return (self.numerical_dof is not None and self.redundant == 0 and not self.violations
                and self.description.intended_dof == self.grubler.dof == self.numerical_dof)

    @property
    def misfit(self) -> str:
        """How a coupled robot misses the arm beyond the coupling's tolerances ("": it fits, or no arm)."""
        coupling = self.description.metadata.get("coupling")
        return CouplingReport.from_dict(coupling).misfit() if coupling else ""

    def verdict(self) -> str:
        """The audit's last line: consistent or not, and how a misfit robot misses the arm."""
        if not self.consistent:
            return "audit: INCONSISTENT"
        misfit = self.misfit
        return "audit: consistent" + (f", but {misfit}" if misfit else "")

    def lines(self) -> list[str]:
        """The printed report."""
        d = self.description
        joints = Counter(j.type for j in d.joints)
        loops = Counter(c.type for c in d.constraints)
        locked = self.grubler.locked_coordinates
        out = [
            f"model: {d.name} ({d.side})",
            f"bodies: {len(d.bodies)} ({', '.join(b.name for b in d.bodies)})",
            f"joints: {len(d.joints)} ({', '.join(f'{t} {n}' for t, n in sorted(joints.items()))})",
            f"coordinates: {self.coordinates} ({locked} locked)",
            f"loop constraints: {len(d.constraints)} ({', '.join(f'{t} {n}' for t, n in sorted(loops.items())) or 'none'})",
            f"coordinate couplers: {len(d.couplers)} ({', '.join(k.name for k in d.couplers) or 'none'})",
            f"declared DOF: {d.intended_dof}",
            f"Grübler DOF: {self.grubler.dof}",
        ]
        coupling = d.metadata.get("coupling")
        if coupling:
            out.append(f"coupling: shoulder axes {coupling['shoulder_offset_m'] * 1e3:.3f} mm / "
                       f"{np.degrees(coupling['shoulder_angle_rad']):.3f} deg apart, elbow axes "
                       f"{coupling['elbow_offset_m'] * 1e3:.3f} mm / {np.degrees(coupling['elbow_angle_rad']):.3f} deg, "
                       f"hand rest to grip {coupling['hand_rest_offset_m'] * 1e3:.3f} mm")
            unfitted = coupling.get("unfitted", {})
            if unfitted:
                given = ", ".join(f"{k} = {v['given']:.4g} m (the subject's {v['subject']:.4g} m)" for k, v in unfitted.items())
                out.append(f"  robot not fitted to the subject: {given}; set the subject's values, or leave the "
                           "fitted lengths out of the parameter set to have them fitted")
        if self.assembly is not None:
            out.append(self.assembly.summary())
        if self.assembly_error:
            out.append(f"assembly failed: {self.assembly_error}")
        out.append(f"numerical DOF: {self.numerical_dof if self.numerical_dof is not None else 'n/a'}")
        out.append(f"redundant constraints: {self.redundant if self.redundant is not None else 'n/a'}")
        out.append(f"rule violations: {len(self.violations)}")
        out += [f"  {v}" for v in self.violations]
        out.append(self.verdict())
        return out


def constraint_rank(jacobian: np.ndarray) -> int:
    """Numerical rank of a constraint Jacobian."""
    if jacobian.size == 0:
        return 0
    s = np.linalg.svd(jacobian, compute_uv=False)
    return int((s > RANK_TOLERANCE * s.max()).sum()) if s.max() > 0 else 0


def audit(desc: ModelDescription) -> DofAudit:
    """Audit `desc`: assemble at its default independent coordinates and rank the constraint Jacobian."""
    plant = Plant(desc)
    violations = rule_violations(desc)
    count = grubler(desc)
    try:
        assembler = Assembler(plant, desc.independent_coordinates)
        q, report = assembler.positions(plant.default_coordinates()[assembler.prescribed])
    except AssemblyError as e:
        return DofAudit(desc, count, len(desc.coordinates), len(plant.rows), None, None, violations, None, str(e))
    rank = constraint_rank(plant.constraint_jacobian(q))
    redundant = len(plant.rows) - rank
    if redundant:
        violations.append(f"rule 6 (no redundant constraints): {redundant} redundant constraint row(s); "
                          "free an out-of-plane motion (e.g. revolute -> cylindrical) instead of loosening tolerances")
    return DofAudit(desc, count, len(desc.coordinates), len(plant.rows), plant.n - rank, redundant, violations, report)

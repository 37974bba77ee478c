"""Plant construction, assembly and the DOF audit."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot.errors import AssemblyError
from armrobot.models import from_dict, model
from armrobot.models.kinematics import body_poses, point_in_ground
from armrobot.plant.assembly import Assembler
from armrobot.plant.audit import audit
from armrobot.plant.system import Plant

from .conftest import plant


def test_audit_of_bundled_models(model_side):
    result = audit(model(*model_side))
    assert (result.grubler.dof, result.numerical_dof, result.redundant) == (2, 2, 0)
    assert result.violations == [] and result.consistent
    lines = result.lines()
    assert "Grübler DOF: 2" in lines and "numerical DOF: 2" in lines and "redundant constraints: 0" in lines


def test_numerical_dof_agrees_with_exudyns_own_count(model_side):
    p = plant(*model_side)
    dof = p.mbs.ComputeSystemDegreeOfFreedom()
    assert int(dof["degreeOfFreedom"]) == 2 and int(dof["redundantConstraints"]) == 0


def test_pin_instead_of_cylinder_gives_redundant_constraints():
    d = model("kinarm-exo").to_dict()
    for j in d["joints"]:
        if j["name"] == "coupler_a":  # the study's failure: all pins, 3-D loops over-constrained
            j["type"] = "revolute"
            j["coordinates"] = j["coordinates"][:1]
    result = audit(from_dict(d))
    assert result.grubler.dof == 1 and result.numerical_dof == 2 and result.redundant == 1
    assert not result.consistent and any("rule 6" in v for v in result.violations)


def test_exudyn_kinematics_match_numpy_tree_kinematics(model_side):
    p = plant(*model_side)
    a = Assembler(p, p.description.independent_coordinates)
    q, _ = a.positions(p.default_coordinates()[a.prescribed] + np.array([0.2, -0.3]))
    poses = body_poses(p.description, dict(zip(p.names, q)))
    exudyn = p.output_positions(q)
    for o in p.description.outputs:
        if o.kind == "position":
            point = point_in_ground(poses, o.body, o.point)
            if o.relative_to:
                R, origin = poses[o.relative_to]
                point = R.T @ (point - origin)
            assert exudyn[o.name] == pytest.approx(float(np.asarray(o.direction) @ point), abs=1e-14)
    # every loop closes in the independent numpy kinematics too
    for c in p.description.constraints:
        pa = point_in_ground(poses, c.body_a, c.frame_a.position)
        pb = point_in_ground(poses, c.body_b, c.frame_b.position)
        assert np.linalg.norm(pa - pb) < 1e-9


def test_assembly_from_perturbed_guess_and_consistent_rates(model_side):
    p = plant(*model_side)
    rng = np.random.default_rng(7)
    a = Assembler(p, p.description.independent_coordinates)
    target = p.default_coordinates()[a.prescribed] + rng.uniform(-0.4, 0.4, 2)
    guess = p.default_coordinates() + rng.uniform(-0.1, 0.1, p.n) * (~np.isin(np.arange(p.n), p.locked))
    q, report = a.positions(target, guess)
    assert report.converged and report.residual <= 1e-10
    np.testing.assert_allclose(q[a.prescribed], target)
    v = a.velocities(q, np.array([0.7, -1.1]))
    assert np.abs(p.constraint_jacobian(q) @ v).max() < 1e-12
    # accelerations: C_q q'' + (C_q q')_q q' = 0, checked by differentiating the velocity constraint in time
    acc = a.accelerations(q, v, np.array([2.0, 3.0]))
    h = 1e-6
    jv = lambda s: p.constraint_jacobian(q + s * v + 0.5 * s * s * acc) @ (v + s * acc)
    assert np.abs((jv(h) - jv(-h)) / (2 * h)).max() < 1e-6


def test_non_assembling_geometry_names_the_constraint():
    d = model("kinarm-exo-4link").to_dict()
    for b in d["bodies"]:
        if b["name"] == "L4":  # coupler 0.2 m longer than the upper arm: the parallelogram cannot close
            b["frames"]["tip"]["position"][0] += 0.2
    for c in d["constraints"]:
        c["frame_a"]["position"][0] += 0.2
    p = Plant(from_dict(d))
    a = Assembler(p, p.description.independent_coordinates)
    with pytest.raises(AssemblyError, match=r"cannot assemble: constraint parallelogram\.[xyz] has residual"):
        a.positions(p.default_coordinates()[a.prescribed])
    result = audit(from_dict(d))
    assert result.numerical_dof is None and not result.consistent and "parallelogram" in result.assembly_error

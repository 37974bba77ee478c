"""Every joint and loop-constraint type of the schema, built into Exudyn and checked
against the numpy tree kinematics and the Grübler count."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot.models import from_dict
from armrobot.models.kinematics import body_poses, point_in_ground
from armrobot.models.rules import grubler
from armrobot.plant.assembly import Assembler
from armrobot.plant.audit import audit
from armrobot.plant.system import Plant

TILT = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # 90° about z


def _body(name, mass=1.0):
    return {"name": name, "mass": mass, "com": [0.1, 0.02, -0.03],
            "inertia": [[0.02, 0.001, 0], [0.001, 0.03, 0.002], [0, 0.002, 0.025]]}


def _coords(prefix, n):
    return [{"name": f"{prefix}{i}", "range": [-3, 3]} for i in range(n)]


def open_chain() -> dict:
    joints = [
        {"name": "j_free", "type": "free", "parent": "ground", "child": "A", "coordinates": _coords("f", 6),
         "parent_frame": {"position": [0.1, 0.2, 0.3], "rotation": TILT}},
        {"name": "j_pri", "type": "prismatic", "parent": "A", "child": "B", "coordinates": _coords("p", 1),
         "parent_frame": {"position": [0.3, 0, 0]}, "child_frame": {"position": [-0.05, 0, 0]}},
        {"name": "j_uni", "type": "universal", "parent": "B", "child": "C", "coordinates": _coords("u", 2),
         "parent_frame": {"position": [0.2, 0.1, 0], "rotation": TILT}},
        {"name": "j_ball", "type": "ball", "parent": "C", "child": "D", "coordinates": _coords("b", 3),
         "parent_frame": {"position": [0, 0.25, 0]}, "child_frame": {"position": [0, -0.1, 0.05], "rotation": TILT}},
        {"name": "j_weld", "type": "weld", "parent": "D", "child": "E", "coordinates": [],
         "parent_frame": {"position": [0.1, 0.1, 0.1], "rotation": TILT}},
        {"name": "j_cyl", "type": "cylindrical", "parent": "E", "child": "F", "coordinates": _coords("c", 2),
         "parent_frame": {"position": [0.2, 0, 0]}},
        {"name": "j_planar", "type": "planar", "parent": "F", "child": "G", "coordinates": _coords("g", 3)},
    ]
    bodies = [_body(n) for n in "ABCDEFG"]
    outputs = [{"name": f"{n}_{k}", "kind": "position", "body": n, "point": [0.05, -0.02, 0.07],
                "direction": d} for n in "ABCDEFG" for k, d in zip("xyz", np.eye(3).tolist())]
    return {"name": "all-joints", "side": "right", "intended_dof": 17, "bodies": bodies, "joints": joints,
            "outputs": outputs, "gravity": [0, -9.81, 0],
            "independent_coordinates": [f"{p}{i}" for p, n in zip("fpubcg", (6, 1, 2, 3, 2, 3)) for i in range(n)]}


def test_every_joint_type_matches_numpy_kinematics():
    desc = from_dict(open_chain())
    p = Plant(desc)
    result = audit(desc)
    assert result.grubler.dof == 17 == result.numerical_dof and result.redundant == 0
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, p.n)
        q[p.locked] = 0.0  # the weld's stand-in coordinate is locked at zero
        poses = body_poses(desc, dict(zip(p.names, q)))
        ours = p.output_positions(q)
        for o in desc.outputs:
            expected = float(np.asarray(o.direction) @ point_in_ground(poses, o.body, o.point))
            assert ours[o.name] == pytest.approx(expected, abs=1e-13)


def test_mass_matrix_is_the_kinetic_energy_of_the_bodies():
    # 1/2 q'ᵀ M q' against the bodies' velocities by finite differences of the numpy kinematics
    desc = from_dict(open_chain())
    p = Plant(desc)
    rng = np.random.default_rng(5)
    q, v = rng.uniform(-1, 1, p.n), rng.uniform(-1, 1, p.n)
    q[p.locked] = v[p.locked] = 0.0
    h = 1e-6
    plus = body_poses(desc, dict(zip(p.names, q + h * v)))
    minus = body_poses(desc, dict(zip(p.names, q - h * v)))
    energy = 0.0
    for b in desc.bodies:
        (Rp, pp), (Rm, pm) = plus[b.name], minus[b.name]
        com_v = ((pp + Rp @ np.asarray(b.com)) - (pm + Rm @ np.asarray(b.com))) / (2 * h)
        R = body_poses(desc, dict(zip(p.names, q)))[b.name][0]
        W = R.T @ (Rp - Rm) / (2 * h)  # body-frame angular velocity, skew form
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        energy += 0.5 * b.mass * com_v @ com_v + 0.5 * w @ b.I @ w
    assert 0.5 * v @ p.mass_matrix(q) @ v == pytest.approx(energy, rel=1e-8)


def four_bar(closure: str) -> dict:
    """Planar four-bar (pins about z) closed by a point_on_line (line along the pin axis) or a point."""
    link = lambda n: {**_body(n, 0.5), "frames": {"tip": {"position": [0.3, 0, 0]}}}
    joints = [
        {"name": "crank", "type": "revolute", "parent": "ground", "child": "K", "coordinates": [{"name": "crank", "default": 0.5}]},
        {"name": "rocker", "type": "revolute", "parent": "ground", "child": "R", "parent_frame": {"position": [0.25, 0, 0]},
         "coordinates": [{"name": "rocker", "default": 0.5}]},
        {"name": "coupler", "type": "revolute", "parent": "K", "child": "C", "parent_frame": {"position": [0.3, 0, 0]},
         "coordinates": [{"name": "coupler", "default": -0.5}]},
    ]
    c = {"name": "close", "type": closure, "body_a": "C", "body_b": "R", "frame_a": {"position": [0.25, 0, 0]},
         "frame_b": {"position": [0.3, 0, 0]}}
    return {"name": "four-bar", "side": "right", "intended_dof": 1, "bodies": [link("K"), link("R"), link("C")],
            "joints": joints, "constraints": [c], "independent_coordinates": ["crank"], "gravity": [0, 0, 0]}


def test_bearing_closure_removes_the_3d_redundancy():
    # study §2.1: 6·3 − [5·3 + 2·1] = 1 with a bearing (point on line); a point closure leaves one redundant row
    bearing = audit(from_dict(four_bar("point_on_line")))
    assert (bearing.grubler.dof, bearing.numerical_dof, bearing.redundant) == (1, 1, 0)
    point = audit(from_dict(four_bar("point")))
    assert (point.grubler.dof, point.numerical_dof, point.redundant) == (0, 1, 1)


def test_weld_loop_constraint_fixes_a_free_body():
    # defaults within 0.3 rad of the weld's orientation: Exudyn's weld equations are stationary at 90° (issue 3)
    coords = [dict(c, default=x) for c, x in zip(_coords("f", 6), [0, 0, 0, 1.3, 0.1, -0.1])]
    d = {"name": "welded", "side": "right", "intended_dof": 0, "bodies": [_body("A")],
         "joints": [{"name": "j", "type": "free", "parent": "ground", "child": "A", "coordinates": coords}],
         "constraints": [{"name": "w", "type": "weld", "body_a": "ground", "body_b": "A",
                          "frame_a": {"position": [0.2, 0.1, 0.0], "rotation": TILT}}]}
    desc = from_dict(d)
    result = audit(desc)
    assert (grubler(desc).dof, result.numerical_dof, result.redundant) == (0, 0, 0)
    p = Plant(desc)
    q, report = Assembler(p, []).positions(np.array([]))
    assert report.converged
    R, pos = body_poses(desc, dict(zip(p.names, q)))["A"]
    np.testing.assert_allclose(pos, [0.2, 0.1, 0.0], atol=1e-10)
    np.testing.assert_allclose(R, np.array(TILT), atol=1e-9)

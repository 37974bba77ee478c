"""Modelica export (MSL 4.0.0 MultiBody), checked without a Modelica compiler that simulates it.

For every bundled model, both sides: every file parses under pymoca's Modelica 3 grammar;
every MSL class the code references exists in MSL 4.0.0 and every modifier names a public
component of its class (MSL 4.0.0's API as data); masses, centres of mass, inertias, joint
axes, frame offsets and force-element parameters read back from the parsed code equal the
description's, and the chain the code describes puts every body where the description does
at the assembled neutral pose, with every loop closed; the world's gravity, every actuator's drive
and rotor, passive moment and friction are on their own coordinate's joint with the description's
sign and parameters, and the force elements' laws are models/forces.py's. Deliberately broken
exports are caught. rumoca (a Modelica compiler) flattens the richest variants against the MSL sources
and finds them balanced. The MSL data live outside the repository: the tests that need them
skip with a message when they are absent ($ARMROBOT_MSL or <checkout>/../shared/msl).

What stays unchecked, since no tool here simulates MSL MultiBody: MSL's own components (the
Revolute's, Body's and World's equations), the export's initialisation and its dynamics in time;
the flat export of the same equations is simulated against the plant (tests/test_modelica_flat.py).
"""

from __future__ import annotations

import functools
import math
import shutil

import numpy as np
import pytest

pytest.importorskip("pymoca", reason="pymoca (PyPI) is a test dependency: pip install -e .[test]")

from armrobot.cli import main  # noqa: E402
from armrobot.errors import ArmrobotError  # noqa: E402
from armrobot.export.modelica import export_modelica  # noqa: E402
from armrobot.fmu.unit import interface  # noqa: E402
from armrobot.models import model  # noqa: E402
from armrobot.models.kinematics import body_poses  # noqa: E402
from armrobot.plant.assembly import Assembler  # noqa: E402
from armrobot.plant.control import variables  # noqa: E402
from armrobot.plant.system import Plant  # noqa: E402

from .oracles import modelica_checks as M  # noqa: E402

BUNDLED = [(m, s) for m in ("kinarm-exo", "kinarm-exo-4link", "arm", "kinarm-exo+arm", "kinarm-exo-4link+arm")
           for s in ("right", "left")]
IDS = [f"{m}-{s}" for m, s in BUNDLED]
PACKAGE = "KinarmPlant"
MSL = M.msl_root()
needs_msl = pytest.mark.skipif(MSL is None, reason="MSL 4.0.0 API data not found (ARMROBOT_MSL or <checkout>/../shared/msl, "
                                                   "outside the repository): set ARMROBOT_MSL to the folder holding "
                                                   "msl-4.0.0-api.json (and MSL-4.0.0/)")


@functools.lru_cache(maxsize=None)
def description(name: str, side: str):
    """A bundled model (the arm models with their passive moments, so those are exported too)."""
    return model(name, side, passive_moments="arm" in name)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The package folder of each bundled model, written once per module."""
    root = tmp_path_factory.mktemp("modelica")
    out = {}
    for name, side in BUNDLED:
        folder = root / f"{name}-{side}".replace("+", "_") / PACKAGE
        export_modelica(description(name, side), folder)
        out[name, side] = folder
    return out


@pytest.fixture(scope="module")
def api():
    if MSL is None:
        pytest.skip("MSL 4.0.0 API data not found (ARMROBOT_MSL or <checkout>/../shared/msl)")
    return M.load_api(MSL)


def assembled(desc) -> dict[str, float]:
    plant = Plant(desc)
    assembler = Assembler(plant, desc.independent_coordinates)
    q, _ = assembler.positions(plant.default_coordinates()[assembler.prescribed])
    return dict(zip(plant.names, q))


@needs_msl
@pytest.mark.parametrize("name,side", BUNDLED, ids=IDS)
def test_files_parse_and_use_only_the_msl_4_api(exported, api, name, side):
    folder = exported[name, side]
    trees = M.parse_package(folder)
    assert set(trees) == {"package.mo", "Interfaces.mo", "Components.mo", "Plant.mo", "Examples.mo"}
    assert 'uses(Modelica(version="4.0.0"))' in (folder / "package.mo").read_text()
    assert M.problems(folder, api, PACKAGE) == []
    rumoca = pytest.importorskip("rumoca", reason="rumoca 0.10 (PyPI) is a test dependency")
    for path in sorted(folder.glob("*.mo")):  # a second, stricter Modelica parser
        assert rumoca.validate_source(path.read_text()) == [], path.name
    examples = M.classes(trees["Examples.mo"])
    assert any(n.endswith("Examples.ConstantTorque") for n in examples)
    assert "experiment" in (folder / "Examples.mo").read_text()


def _frame(by_comment: dict, comment: str):
    """(R, p) of a fixed frame component (identity when the export left it out)."""
    if comment not in by_comment:
        return np.eye(3), np.zeros(3)
    return M.relative_pose(by_comment[comment][1], {})


def _same(a, b, atol: float = 1e-15) -> bool:
    return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=0.0, atol=atol))


def read_back_mismatches(desc, folder) -> list[str]:
    """What the parsed code says differently from the description: masses, centres of mass,
    inertias, joint frames and axes, locked values, loop frames, rotor inertias, passive moments."""
    found = M.by_comment(M.find_plant(folder))
    get = lambda sym, k: M.value(M.modifiers(sym)[k])  # noqa: E731
    out = []
    for b in desc.bodies:
        sym = found[f"body '{b.name}'"][1]
        I = b.I
        inertia = [get(sym, f"I_{i}{j}") for i, j in ((1, 1), (2, 2), (3, 3), (2, 1), (3, 1), (3, 2))]
        if get(sym, "m") != b.mass or not _same(get(sym, "r_CM"), b.com, 0) or \
                inertia != [I[0, 0], I[1, 1], I[2, 2], I[1, 0], I[2, 0], I[2, 1]]:
            out.append(f"body {b.name!r}")
    for j in desc.joints:
        R, p = _frame(found, f"joint '{j.name}' frame on the parent")
        if not (_same(R, j.parent_frame.R) and _same(p, j.parent_frame.p)):
            out.append(f"joint {j.name!r} parent frame")
        R, p = _frame(found, f"joint '{j.name}' frame on the child (inverse)")
        if not (_same(R.T, j.child_frame.R) and _same(-R.T @ p, j.child_frame.p)):
            out.append(f"joint {j.name!r} child frame")
        for c in j.coordinates:
            comment = next(k for k in found if k.startswith("coordinate") and f"'{c.name}'" in k)
            sym, axis = found[comment][1], np.asarray(c.axis) / np.linalg.norm(c.axis)
            if c.locked and c.kind == "rotation":
                ok = _same(get(sym, "n"), axis) and np.isclose(np.radians(get(sym, "angle")), c.default, rtol=0, atol=1e-15)
            elif c.locked:
                ok = _same(get(sym, "r"), axis * c.default)
            else:  # a Cylindrical's slide may run along -n (its s is then minus the coordinate)
                ok = _same(get(sym, "n"), axis) or (c.kind == "translation" and _same(get(sym, "n"), -axis))
            if not ok:
                out.append(f"coordinate {c.name!r}")
    for c in desc.constraints:
        if f"loop '{c.name}' ({c.type})" not in found:
            out.append(f"loop {c.name!r} missing")
        for body, frame in ((c.body_a, c.frame_a), (c.body_b, c.frame_b)):
            R, p = _frame(found, f"loop '{c.name}' frame on '{body}'")
            if not _same(p, frame.p) or (c.type == "weld" and not _same(R, frame.R)):
                out.append(f"loop {c.name!r} frame on {body!r}")
    for a in desc.actuators:
        if f"actuator '{a.name}'" not in found or (a.rotor_inertia and get(found[f"actuator '{a.name}' rotor"][1], "J")
                                                   != a.rotor_inertia):
            out.append(f"actuator {a.name!r}")
    for m in desc.passive_moments:
        sym = found[f"passive moment '{m.name}'"][1]
        if [get(sym, k) for k in ("q_low", "q_high", "k_low", "k_high", "rate", "damping")] != \
                [m.q_low, m.q_high, m.k_low, m.k_high, m.rate, m.damping]:
            out.append(f"passive moment {m.name!r}")
    return out


def pose_mismatches(desc, folder) -> list[str]:
    """Bodies the chain evaluated from the parsed code alone (frames, axes, start values,
    connections) puts elsewhere than the description at its assembled neutral pose, and loops
    it leaves open."""
    plant = M.find_plant(folder)
    poses, found = M.frame_poses(plant), M.by_comment(plant)
    ours = body_poses(desc, assembled(desc))
    out = []
    for b in desc.bodies:
        R, p = poses[f"{found[f'body {b.name!r}'][0]}.frame_a"]
        if np.abs(R - ours[b.name][0]).max() > 1e-12 or np.abs(p - ours[b.name][1]).max() > 1e-12:
            out.append(f"body {b.name!r}")
    for c in desc.constraints:
        loop = found[f"loop '{c.name}' ({c.type})"][0]
        (Ra, pa), (Rb, pb) = poses[f"{loop}.frame_a"], poses[f"{loop}.frame_b"]
        if np.linalg.norm(pa - pb) > 1e-9 or (c.type == "weld" and np.abs(Ra - Rb).max() > 1e-9):
            out.append(f"loop {c.name!r}")
    return out


@pytest.mark.parametrize("name,side", BUNDLED, ids=IDS)
def test_read_back_equals_the_description(exported, name, side):
    assert read_back_mismatches(description(name, side), exported[name, side]) == []


@pytest.mark.parametrize("name,side", BUNDLED, ids=IDS)
def test_the_code_places_every_body_and_closes_every_loop(exported, name, side):
    assert pose_mismatches(description(name, side), exported[name, side]) == []


def _signals(folder) -> dict[str, str]:
    """Plant's top-level signals from the parsed code: dotted name -> input / output."""
    trees = M.parse_package(folder)
    connectors = {n.rsplit(".", 1)[-1]: c for n, c in M.classes(trees["Interfaces.mo"]).items()}
    plant = M.find_plant(folder)

    def leaves(c, prefix):
        for n, s in c.symbols.items():
            t = str(s.type)
            if t.endswith("RealInput") or t.endswith("RealOutput"):
                yield f"{prefix}{n}", "input" if t.endswith("RealInput") else "output"
            else:
                yield from leaves(connectors[t.rsplit(".", 1)[-1]], f"{prefix}{n}.")

    out = {}
    for n, s in plant.symbols.items():
        if str(s.type).startswith(f"{PACKAGE}.Interfaces."):
            out.update(leaves(connectors[str(s.type).rsplit(".", 1)[-1]], f"{n}."))
    return out


@pytest.mark.parametrize("name,side,arm", [("kinarm-exo", "right", "none"), ("kinarm-exo-4link", "left", "none"),
                                           ("kinarm-exo+arm", "left", "active"),
                                           ("kinarm-exo-4link+arm", "right", "active")])
def test_signal_names_are_the_fmus(exported, name, side, arm):
    fmu = {v.name: v.causality for v in interface({"arm": arm, "side": side}) if v.causality in ("input", "output")}
    assert _signals(exported[name, side]) == fmu


@pytest.mark.parametrize("name,side", [(m, s) for m, s in BUNDLED if m != "arm"],
                         ids=[i for i in IDS if not i.startswith("arm-")])
def test_signal_equations_give_the_fmus_values(exported, name, side):
    """robot.motorN.phi, robot.shoulder|elbow.phi, robot.hand.x|y and the arm's coordinates as the
    parsed code computes them at its start pose equal the FMU's variables at that pose."""
    desc = description(name, side)
    plant = Plant(desc)
    values = assembled(desc)
    q = np.array([values[n] for n in plant.names])
    fmu = variables(plant, q, np.zeros_like(q))
    hand = plant.output_positions(q)
    pre = "robot." if name.endswith("+arm") else ""
    fmu.update({"robot.hand.x": hand[f"{pre}HandX"], "robot.hand.y": hand[f"{pre}HandY"]})
    code = M.signal_values(M.find_plant(exported[name, side]))
    assert {k for k in code if not k.startswith("interaction.")} == set(fmu)
    for k, v in fmu.items():
        assert code[k] == pytest.approx(v, abs=1e-12), k


def _connections(plant) -> set[frozenset]:
    return {frozenset((str(e.left), str(e.right))) for e in plant.equations if isinstance(e, M.ast.ConnectClause)}


def _element_law(components: str, model: str) -> str:
    """The right-hand side of ``tau = ...;`` in model `model` of Components.mo's text."""
    import re

    block = components[components.index(f"model {model} "):components.index(f"end {model};")]
    return re.search(r"^\s*tau = (.+);$", block, re.M)[1]


@pytest.mark.parametrize("name,side", [(m, s) for m, s in BUNDLED if m != "arm"],
                         ids=[i for i in IDS if not i.startswith("arm-")])
def test_gravity_actuators_and_force_elements_term_by_term(tmp_path, name, side):
    """What the read-back leaves out, term by term against the description: the world's gravity;
    each actuator's drive and rotor on its own coordinate's joint (axis and support), its torque the
    FMU input times the coefficient of the angle it is conjugate to (-1 on the left: L1Ang = pi -
    shoulder); each passive moment and friction (added here) on its joint, flange_b on the axis,
    with its parameters; and the two force elements' laws in Components.mo, as MSL's compliant
    elements act (the joint feels -tau), evaluated against models/forces.py's at sample states."""
    from dataclasses import replace

    from armrobot.models.forces import JointFriction, PassiveMoment

    base = description(name, side)
    desc = replace(base, frictions=tuple(JointFriction(f"{a.name}_friction", a.coordinate, 0.03 + 0.01 * k, 0.02, 0.04)
                                          for k, a in enumerate(base.actuators[:2])))
    folder = tmp_path / PACKAGE
    export_modelica(desc, folder)
    plant = M.find_plant(folder)
    found, links = M.by_comment(plant), _connections(plant)
    world = M.modifiers(found["gravity of the description"][1])
    assert np.asarray(M.value(world["n"]), float) * float(M.value(world["g"])) == pytest.approx(desc.gravity, abs=1e-15)
    joint = {c.name: found[next(k for k in found if k.startswith("coordinate") and f"'{c.name}'" in k)][0]
             for j in desc.joints for c in j.coordinates}
    equations = {str(e.left): e.right for e in plant.equations if isinstance(e, M.ast.Equation)}
    inputs = {v.name for v in interface({"arm": "active" if "+arm" in name else "none", "side": side})
              if v.causality == "input"}
    for a in desc.actuators:
        drive, j = found[f"actuator '{a.name}'"][0], joint[a.coordinate]
        assert {frozenset((f"{drive}.flange", f"{j}.axis")), frozenset((f"{drive}.support", f"{j}.support"))} <= links
        if a.rotor_inertia:
            assert frozenset((f"{found[f'actuator {a.name!r} rotor'][0]}.flange_a", f"{j}.axis")) in links
        fmu = f"robot.motor{a.channel[1]}.tau" if a.channel else f"{a.name}.tau"
        assert fmu in inputs, a.name
        weight = desc.output(a.conjugate_output).terms[a.coordinate] if a.conjugate_output else 1.0
        assert weight == (-1.0 if side == "left" and a.channel else 1.0)  # the mirror: a global angle is pi - a
        assert M.evaluate(equations[f"{drive}.tau"], {fmu: 1.0}) == weight, a.name
    elements = [(m, "passive moment") for m in desc.passive_moments] + [(f, "friction") for f in desc.frictions]
    assert len(desc.frictions) == 2 and (len(desc.passive_moments) > 0) == ("+arm" in name)
    for m, kind in elements:
        element, j = found[f"{kind} '{m.name}'"][0], joint[m.coordinate]
        assert {frozenset((f"{element}.flange_a", f"{j}.support")), frozenset((f"{element}.flange_b", f"{j}.axis"))} <= links
        mods = M.modifiers(found[f"{kind} '{m.name}'"][1])
        fields = ("viscous", "coulomb", "smoothing") if kind == "friction" else (
            "q_low", "q_high", "k_low", "k_high", "rate", "damping")
        assert [M.value(mods[k]) for k in fields] == [getattr(m, k) for k in fields], m.name
    components = (folder / "Components.mo").read_text()
    laws = {PassiveMoment: _element_law(components, "PassiveMoment"), JointFriction: _element_law(components, "JointFriction")}
    samples = [PassiveMoment("p", "q", -0.3, 1.9, 0.7, 1.3, 6.0, 0.05), JointFriction("f", "q", 0.04, 0.02, 0.05)]
    for element in samples:
        law = laws[type(element)]
        for q, w in ((-0.2, 0.3), (1.8, -0.7), (0.5, 0.01)):
            env = {"exp": math.exp, "tanh": math.tanh, "phi_rel": q, "w_rel": w,
                   **{k: getattr(element, k) for k in vars(element) if k not in ("name", "coordinate")}}
            on_the_joint = -eval(law, {"__builtins__": {}}, env)  # our own generated text, not a user's file
            assert on_the_joint == pytest.approx(element.moment(q, w), rel=1e-14, abs=1e-15), (type(element), q, w)


# -- broken exports are caught --------------------------------------------------------------------

@pytest.fixture
def broken(exported, tmp_path):
    """A copy of one export, to break."""
    folder = tmp_path / PACKAGE
    shutil.copytree(exported["kinarm-exo-4link", "right"], folder)
    return folder


def _replace(path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_a_syntax_error_is_caught(broken):
    _replace(broken / "Plant.mo", "equation\n", "equation\n  x = ;\n")
    with pytest.raises(Exception, match="input|extraneous|mismatched|expecting"):
        M.parse_package(broken)


@needs_msl
def test_an_unknown_class_is_caught(broken, api):
    _replace(broken / "Plant.mo", "Joints.Revolute ", "Joints.Revolut ")
    assert any("unknown MSL class Modelica.Mechanics.MultiBody.Joints.Revolut" in p
               for p in M.problems(broken, api, PACKAGE))


@needs_msl
def test_an_unknown_modifier_is_caught(broken, api):
    _replace(broken / "Plant.mo", "useAxisFlange=", "useAxisFlanges=")
    assert any("has no public component 'useAxisFlanges'" in p for p in M.problems(broken, api, PACKAGE))


def test_a_drifted_value_is_caught(broken):
    """A mass, a joint axis or a frame offset that differs from the description fails the read-back."""
    desc = description("kinarm-exo-4link", "right")
    assert read_back_mismatches(desc, broken) == [] and pose_mismatches(desc, broken) == []
    name = M.by_comment(M.find_plant(broken))["body 'L1'"][0]
    _replace(broken / "Plant.mo", f"{name}(m={desc.body('L1').mass!r}", f"{name}(m={desc.body('L1').mass + 0.01!r}")
    assert read_back_mismatches(desc, broken) == ["body 'L1'"]
    elbow = desc.joints[[j.name for j in desc.joints].index("elbow")]
    offset = "{" + ", ".join(repr(x + 0.0) for x in elbow.parent_frame.position) + "}"
    _replace(broken / "Plant.mo", f"r={offset}", "r={0.3, 0.0, 0.0}")
    assert "joint 'elbow' parent frame" in read_back_mismatches(desc, broken)
    assert "body 'L2'" in pose_mismatches(desc, broken)


# -- a Modelica compiler: rumoca flattens the export against the MSL sources -------------------------

RUMOCA_CASES = [("kinarm-exo-4link+arm", "left", "Plant"), ("kinarm-exo-4link+arm", "left", "Examples.ConstantTorque"),
                ("kinarm-exo", "right", "Plant")]


@pytest.fixture(scope="module")
def rumoca_session(tmp_path_factory):
    """One rumoca session (it caches the MSL it has read) over the MSL sources and a folder
    holding the exports of the cases, each under its own package name."""
    rumoca = pytest.importorskip("rumoca", reason="rumoca 0.10 (PyPI) is a test dependency")
    if MSL is None or not (MSL / "MSL-4.0.0").is_dir():
        pytest.skip("MSL 4.0.0 sources not found (ARMROBOT_MSL or <checkout>/../shared/msl)")
    root = tmp_path_factory.mktemp("rumoca")
    packages = {}
    for name, side, _ in RUMOCA_CASES:
        package = "P" + "".join(ch for ch in f"{name}{side}".title() if ch.isalnum())
        if (name, side) not in packages:
            export_modelica(description(name, side), root / package)
            packages[name, side] = root / package
    return rumoca.Session(roots=[str(MSL / "MSL-4.0.0"), str(root)]), packages


@pytest.mark.parametrize("name,side,cls", RUMOCA_CASES, ids=[f"{n}-{s}-{c}" for n, s, c in RUMOCA_CASES])
def test_rumoca_flattens_the_export_and_finds_it_balanced(rumoca_session, name, side, cls):
    session, packages = rumoca_session
    folder = packages[name, side]
    structure = session.load(str(folder / "package.mo"), model=f"{folder.name}.{cls}").structure()
    assert structure.is_balanced and structure.n_equations == structure.n_unknowns


def test_cli_export_modelica(tmp_path, capsys):
    out = tmp_path / "ExoPlant"
    assert main(["export-modelica", "kinarm-exo-4link", "--out", str(out)]) == 0
    assert "package ExoPlant" in (out / "package.mo").read_text()
    assert main(["export-modelica", "kinarm-exo-4link", "--out", str(out)]) == 2  # not over a non-empty folder
    assert "--force" in capsys.readouterr().err
    assert main(["export-modelica", "kinarm-exo-4link", "--side", "left", "--out", str(out), "--force"]) == 0
    assert main(["export-modelica", "kinarm-exo-4link", "--out", str(tmp_path / "not-an-identifier")]) == 2
    with pytest.raises(ArmrobotError, match="identifier"):
        export_modelica(description("arm", "right"), tmp_path / "1bad")

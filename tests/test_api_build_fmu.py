"""build-fmu on a par with the other commands: description files, subject options, umask, names."""

from __future__ import annotations

import json
import os
import zipfile
from xml.etree import ElementTree

import pytest

from armrobot.cli import main


def _read(fmu, name: str) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read(name).decode()


def _variables(fmu) -> dict[str, dict]:
    root = ElementTree.fromstring(_read(fmu, "modelDescription.xml"))
    return {v.get("name"): dict(v.attrib) for v in root.iter("ScalarVariable")}


def _model_name(fmu) -> str:
    return ElementTree.fromstring(_read(fmu, "modelDescription.xml")).get("modelName")


SUBJECT = ["--sex", "female", "--height", "1.65", "--mass", "60", "--forearm", "0.25"]


def test_subject_options_shape_the_fmu_as_they_shape_describe(tmp_path):
    described = tmp_path / "described.json"
    assert main(["describe", "kinarm-exo+arm", *SUBJECT, "--passive-moments", "--out", str(described)]) == 0
    fmu = tmp_path / "subject.fmu"
    assert main(["build-fmu", "--model", "kinarm-exo", "--arm", "passive", *SUBJECT, "--out", str(fmu)]) == 0
    embedded = json.loads(_read(fmu, "resources/armrobot_description.json"))
    assert embedded == json.loads(described.read_text())
    assert embedded["metadata"]["arm"]["subject"]["sex"] == "female"
    build = json.loads(_read(fmu, "resources/armrobot_build.json"))
    assert build["subject"] == {"sex": "female", "height": 1.65, "mass": 60.0, "measured": {"forearm": 0.25}}
    assert _model_name(fmu) == "kinarm-exo+arm"  # one clean name, no "(kinarm-exo+arm)" after it


@pytest.mark.parametrize("model, arm", [("kinarm-exo-4link", "none"), ("kinarm-exo-4link+arm", "active")])
def test_a_description_file_builds_an_fmu_like_a_bundled_name(model, arm, tmp_path):
    path = tmp_path / "model.json"
    assert main(["describe", model, "--out", str(path)]) == 0
    fmu = tmp_path / "from_file.fmu"
    assert main(["build-fmu", "--model", str(path), "--fmi", "3", "--out", str(fmu)]) == 0
    build = json.loads(_read(fmu, "resources/armrobot_build.json"))
    assert build["arm"] == arm and (build["subject"] is None) == (arm == "none")
    assert json.loads(_read(fmu, "resources/armrobot_description.json")) == json.loads(path.read_text())
    assert ElementTree.fromstring(_read(fmu, "modelDescription.xml")).get("modelName") == model


def test_a_description_file_and_a_contradicting_arm_is_one_clear_error(tmp_path, capsys):
    path = tmp_path / "robot.json"
    assert main(["describe", "kinarm-exo-4link", "--out", str(path)]) == 0
    capsys.readouterr()
    assert main(["build-fmu", "--model", str(path), "--arm", "active", "--out", str(tmp_path / "x.fmu")]) == 2
    assert f"{path} describes a model with arm: none, not --arm active" in capsys.readouterr().err


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_fmus_are_written_with_the_users_umask(umask, mode, tmp_path):
    old = os.umask(umask)
    try:
        assert main(["build-fmu", "--model", "kinarm-exo-4link", "--out", str(tmp_path / "m.fmu")]) == 0
    finally:
        os.umask(old)
    assert (tmp_path / "m.fmu").stat().st_mode & 0o777 == mode


def test_every_variable_of_an_arm_fmu_is_described(tmp_path):
    fmu = tmp_path / "arm.fmu"
    assert main(["build-fmu", "--model", "kinarm-exo-4link", "--arm", "passive", "--out", str(fmu)]) == 0
    variables = _variables(fmu)
    assert {"solver.assembly_tolerance", "arm.subject.height", "arm.subject.mass"} <= set(variables)
    assert [n for n, v in variables.items() if not v.get("description")] == []


def test_robot_plus_arm_means_the_relaxed_arm_and_refuses_arm_none(tmp_path, capsys):
    fmu = tmp_path / "plus.fmu"
    assert main(["build-fmu", "--model", "kinarm-exo-4link+arm", "--out", str(fmu)]) == 0
    assert json.loads(_read(fmu, "resources/armrobot_build.json"))["arm"] == "passive"
    capsys.readouterr()
    assert main(["build-fmu", "--model", "kinarm-exo-4link+arm", "--arm", "none", "--out", str(tmp_path / "x.fmu")]) == 2
    assert "--arm none contradicts it" in capsys.readouterr().err


def test_a_partial_parameter_set_in_build_fmu_says_what_it_changed(tmp_path, capsys):
    partial = tmp_path / "mine.json"
    partial.write_text(json.dumps({"L1_M": 2.1}))
    fmu = tmp_path / "mine.fmu"
    assert main(["build-fmu", "--model", "kinarm-exo-4link", "--params", str(partial), "--out", str(fmu)]) == 0
    assert f"{partial}: 1 parameter(s) changed from the bundled set: L1_M" in capsys.readouterr().err
    build = json.loads(_read(fmu, "resources/armrobot_build.json"))
    assert build["parameters"]["L1_M"] == 2.1 and len(build["parameters"]) == 22  # the full set travels along


def test_the_fmu_starts_with_the_subject_it_was_built_for_and_keeps_sex_and_lengths_on_a_rebuild(tmp_path):
    from armrobot.fmu.unit import PlantUnit
    from armrobot.models import library
    from armrobot.models.arms.anthropometry import Subject

    fmu = tmp_path / "subject.fmu"
    assert main(["build-fmu", "--model", "kinarm-exo-4link", "--arm", "passive", *SUBJECT, "--out", str(fmu)]) == 0
    described = ElementTree.fromstring(_read(fmu, "modelDescription.xml"))
    for name, value in (("arm.subject.height", 1.65), ("arm.subject.mass", 60.0)):
        assert float(described.find(f".//ScalarVariable[@name='{name}']/Real").get("start")) == value
    resources = tmp_path / "resources"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path, [n for n in z.namelist() if n.startswith("resources/")])
    unit = PlantUnit(resources)
    assert (unit.get("arm.subject.height"), unit.get("arm.subject.mass")) == (1.65, 60.0)
    unit.set("arm.subject.height", 1.70)
    rebuilt = unit.description()
    expected = library.coupled("kinarm-exo-4link", "right", None,
                               Subject("female", 1.70, 60.0, (("forearm", 0.25),)), passive_moments=True)
    assert rebuilt.metadata["arm"]["subject"] == expected.metadata["arm"]["subject"]
    assert [b.mass for b in rebuilt.bodies] == [b.mass for b in expected.bodies]


def test_a_description_file_fmu_refuses_another_side_in_one_line(tmp_path):
    from armrobot.fmu.unit import PlantUnit, UnitError

    path = tmp_path / "model.json"
    assert main(["describe", "kinarm-exo-4link", "--out", str(path)]) == 0
    fmu = tmp_path / "from_file.fmu"
    assert main(["build-fmu", "--model", str(path), "--out", str(fmu)]) == 0
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path, [n for n in z.namelist() if n.startswith("resources/")])
    unit = PlantUnit(tmp_path / "resources")
    unit.set("side", "left")
    with pytest.raises(UnitError, match="description file .* side and subject are fixed"):
        unit.description()


@pytest.mark.parametrize("given, fitted", [({"L1": 0.31}, False), ({"MOTOR1_I": 0.002}, True)])
def test_a_parameter_file_is_read_once_for_the_model_and_the_fit_the_library_gives(given, fitted, tmp_path,
                                                                                  monkeypatch):
    from armrobot.fmu.builder import build_fmu
    from armrobot.fmu.unit import BUILD_FILE, DESCRIPTION_FILE
    from armrobot.models import library
    from armrobot.models.robots import params

    path = tmp_path / "mine.json"
    path.write_text(json.dumps(given))
    expected = library.model("kinarm-exo-4link+arm", parameters=path, passive_moments=True)  # the oracle
    reads, read = [], params.read_json_object
    monkeypatch.setattr(params, "read_json_object", lambda source: reads.append(source) or read(source))
    fmu = build_fmu("kinarm-exo-4link", tmp_path / "mine.fmu", arm="passive", parameters=path)
    assert reads == [path]
    build = json.loads(_read(fmu, f"resources/{BUILD_FILE}"))
    assert build["fit_to_subject"] is fitted
    assert build["parameters"] == {**params.load(params.bundled("kinarm_exo_4link_params.json")), **given}
    assert json.loads(_read(fmu, f"resources/{DESCRIPTION_FILE}")) == json.loads(json.dumps(expected.to_dict()))
    upper_arm = expected.metadata["arm"]["subject"]["lengths"]["upper_arm"]
    assert expected.metadata["robot"]["parameters"]["L1"] == (upper_arm if fitted else 0.31)

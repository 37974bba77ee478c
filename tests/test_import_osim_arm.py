"""import-osim --model ROBOT+arm: an FMU of the imported description has the arm of the bundled
default (build-fmu --model ROBOT+arm: passive, with the arm's passive joint moments) when asked
with --passive-moments, which takes the model's passive moments for a file that has none; without
it the command says why the arm is active."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("opensim", reason="OpenSim (the test extras) reads and writes .osim files")

from armrobot.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    path = tmp_path_factory.mktemp("osim") / "kinarm.osim"
    assert main(["export-osim", "kinarm-exo+arm", "--out", str(path)]) == 0  # no passive moments in it
    return path


def _passive_moments(path) -> list[dict]:
    return sorted(json.loads(path.read_text())["passive_moments"], key=lambda m: m["name"])


def test_import_with_passive_moments_gives_the_bundled_defaults_passive_arm_fmu(exported, tmp_path, capsys):
    imported = tmp_path / "imported.json"
    assert main(["import-osim", str(exported), "--model", "kinarm-exo+arm", "--passive-moments",
                 "--out", str(imported)]) == 0
    bundled = tmp_path / "bundled.json"
    assert main(["describe", "kinarm-exo+arm", "--passive-moments", "--out", str(bundled)]) == 0
    assert _passive_moments(imported) == _passive_moments(bundled) != []
    capsys.readouterr()
    for model, out in ((str(imported), tmp_path / "imported.fmu"), ("kinarm-exo+arm", tmp_path / "default.fmu")):
        assert main(["build-fmu", "--model", model, "--out", str(out)]) == 0
        assert "arm: passive (passive joint moments)" in capsys.readouterr().out


def test_import_without_passive_moments_says_why_its_arm_is_active(exported, tmp_path, capsys):
    imported = tmp_path / "imported.json"
    assert main(["import-osim", str(exported), "--model", "kinarm-exo+arm", "--out", str(imported)]) == 0
    err = capsys.readouterr().err
    assert f"armrobot: note: {exported}: the arm has no passive joint moments" in err and "--passive-moments" in err
    assert _passive_moments(imported) == []

"""Small things a new user met: `armrobot --version`, a hint to set PYTHONPATH for a
module:Class that cannot be imported, and `armrobot system` carrying the plant FMU's default
experiment into the SSP so that `armrobot cosim x.ssp` runs without --step / --stop-time."""

from __future__ import annotations

import csv
import zipfile
from importlib.metadata import version
from xml.etree.ElementTree import fromstring

import pytest

from armrobot.cli import main


def test_version_names_the_installed_distribution(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.startswith(f"armrobot {version('armrobot')} (Python 3.")


def test_a_module_class_that_cannot_be_imported_hints_at_pythonpath(tmp_path, capsys, monkeypatch):
    assert main(["system", "--python", "no_such_controller_module:Mine", "--out", str(tmp_path / "s.ssp")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "No module named 'no_such_controller_module'" in err
    assert "no_such_controller_module.py on the Python path" in err and "PYTHONPATH=" in err
    (tmp_path / "uses_missing.py").write_text("import no_such_dependency_xyz\n")  # the module is found: no hint
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["system", "--python", "uses_missing:Mine", "--out", str(tmp_path / "s.ssp")]) == 2
    err = capsys.readouterr().err
    assert "No module named 'no_such_dependency_xyz'" in err and "PYTHONPATH" not in err


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    from armrobot.controllers.torques import Passive
    from armrobot.fmu.builder import build_fmu
    from armrobot.fmu.controllers import build_controller_fmu

    folder = tmp_path_factory.mktemp("experiment")
    return build_fmu("kinarm-exo-4link", folder / "plant.fmu"), build_controller_fmu(Passive(), folder / "zero.fmu")


def _declared(fmu) -> tuple[float, float]:
    """(stopTime, stepSize) of the FMU's modelDescription.xml, read with ElementTree (not fmpy)."""
    with zipfile.ZipFile(fmu) as z:
        node = fromstring(z.read("modelDescription.xml")).find("DefaultExperiment")
    return float(node.get("stopTime")), float(node.get("stepSize"))


def _rows(path) -> list[dict]:
    return list(csv.DictReader(path.open()))


def test_system_carries_the_plant_fmus_default_experiment_into_the_ssp(fmus, tmp_path, capsys):
    plant, zero = fmus
    stop, step = _declared(plant)
    ssp = tmp_path / "reach.ssp"
    assert main(["system", "--fmu", str(zero), "--fmu", str(plant), "--out", str(ssp)]) == 0
    assert f"stop time {stop:g} s (plant's DefaultExperiment), step {step:g} s (plant's" in capsys.readouterr().out
    out = tmp_path / "run.csv"
    assert main(["cosim", str(ssp), "--out", str(out)]) == 0  # no --stop-time, no --step
    times = [float(r["time"]) for r in _rows(out)]
    assert times[-1] == pytest.approx(stop) and len(times) == round(stop / step) + 1
    given = tmp_path / "given.ssp"  # a value given on the command line wins; the other still comes from the FMU
    assert main(["system", "--fmu", str(plant), "--fmu", str(zero), "--step", "0.01", "--out", str(given)]) == 0
    assert "step 0.01 s," not in capsys.readouterr().out
    out = tmp_path / "given.csv"
    assert main(["cosim", str(given), "--out", str(out)]) == 0
    times = [float(r["time"]) for r in _rows(out)]
    assert times[-1] == pytest.approx(stop) and len(times) == round(stop / 0.01) + 1


def test_a_system_without_an_experiment_still_asks_cosim_for_one(fmus, tmp_path, capsys):
    _, zero = fmus  # a controller FMU declares no DefaultExperiment
    ssp = tmp_path / "bare.ssp"
    assert main(["system", "--fmu", str(zero), "--out", str(ssp)]) == 0
    assert "default experiment: none" in capsys.readouterr().out
    assert main(["cosim", str(ssp), "--out", str(tmp_path / "x.csv")]) == 2
    assert "give the stop time and the step" in capsys.readouterr().err

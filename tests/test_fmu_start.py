"""Starting a Python-hosted plant FMU: its embedded description skips the schema check only while
it is the copy the build validated (its hash recorded in the build); an edited copy is checked
again. (The standalone FMU reads its model data only, whose checksum its binary checks:
tests/test_standalone_model_data.py.)"""

from __future__ import annotations

import json

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from armrobot.fmu.builder import build_fmu
from armrobot.fmu.unit import DESCRIPTION_FILE, PlantUnit

from .test_fmu import Instance


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_fmu("kinarm-exo-4link", tmp_path_factory.mktemp("start") / "plant.fmu", platforms="host",
                     runtime="python")


def test_the_unchanged_embedded_description_is_trusted_and_an_edited_one_is_checked(fmu, tmp_path, capfd):
    resources = tmp_path / "unchanged"
    extract(str(fmu), str(resources))
    assert PlantUnit(resources / "resources")._description_checked
    edited = tmp_path / "edited"
    extract(str(fmu), str(edited))
    path = edited / "resources" / DESCRIPTION_FILE
    description = json.loads(path.read_text())
    description["intended_dof"] = "two"
    path.write_text(json.dumps(description, indent=1))
    assert not PlantUnit(edited / "resources")._description_checked
    f = Instance(fmu, initialize=False)
    f.fmu.exitInitializationMode()  # the build's copy: starts
    f.fmu.freeInstance()
    md = read_model_description(str(fmu))
    g = FMU2Slave(guid=md.guid, unzipDirectory=str(edited), modelIdentifier=md.coSimulation.modelIdentifier)
    g.instantiate(loggingOn=True)
    g.setupExperiment(startTime=0.0)
    g.enterInitializationMode()
    with pytest.raises(FMICallException):
        g.exitInitializationMode()
    g.freeInstance()
    assert "embedded description: field intended_dof" in capfd.readouterr().out

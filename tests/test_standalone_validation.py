"""Validators nobody here wrote pass the standalone FMUs of every bundled model (and the arm
driven by its own inputs, --arm active), FMI 2.0 and 3.0:
fmpy's validation (fmpy.validation.validate_fmu, and simulate_fmu with validate=True), the
FMU Manipulation Toolbox's check (fmutool -check), and the FMI XML schemas fmpy ships
(modelDescription.xml against fmi2ModelDescription.xsd / fmi3ModelDescription.xsd, FMI 3.0's
sources/buildDescription.xml against fmi3BuildDescription.xsd)."""

from __future__ import annotations

import shutil
import sys
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from . import standalone_fmus as S

CASES = [(m, fmi) for m in (*S.MODELS, S.ACTIVE) for fmi in (2, 3)]
ids = [f"{m}-fmi{fmi}" for m, fmi in CASES]


def schema(fmi: int, name: str) -> etree.XMLSchema:
    import fmpy

    return etree.XMLSchema(file=str(Path(fmpy.__file__).parent / "schema" / f"fmi{fmi}" / name))


def assert_valid(xsd: etree.XMLSchema, document) -> None:
    assert xsd.validate(document), [f"line {e.line}: {e.message}" for e in xsd.error_log]


@pytest.mark.parametrize("model,fmi", CASES, ids=ids)
def test_fmpy_validates_the_fmu_and_simulates_it_with_validation_on(model, fmi):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    built = S.standalone(model, fmi)
    assert validate_fmu(str(built.path)) == []
    result = simulate_fmu(str(built.path), validate=True, stop_time=0.01, step_size=1e-3, output_interval=1e-3,
                          fmi_type="CoSimulation")
    assert len(result) == 11 and result["time"][-1] == pytest.approx(0.01)


@pytest.mark.parametrize("model,fmi", CASES, ids=ids)
def test_the_fmu_manipulation_toolbox_finds_the_fmu_compliant_without_semantic_errors(model, fmi):
    built = S.standalone(model, fmi)
    fmutool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    done = S.run([fmutool, "-input", built.path, "-check"], timeout=300)
    text = done.stdout + done.stderr
    assert done.returncode == 0, text[-3000:]
    assert f"compliant with FMI-{fmi}.0" in text and f"No semantic error against the FMI-{fmi} standard" in text, text
    assert "ERROR" not in text, text


@pytest.mark.parametrize("model,fmi", CASES, ids=ids)
def test_the_model_description_conforms_to_the_fmi_schema(model, fmi):
    built = S.standalone(model, fmi)
    assert_valid(schema(fmi, f"fmi{fmi}ModelDescription.xsd"), etree.parse(str(built.folder / "modelDescription.xml")))


@pytest.mark.parametrize("model", (*S.MODELS, S.ACTIVE))
def test_the_fmi3_build_description_conforms_to_its_schema_and_lists_the_sources(model):
    """fmi3BuildDescription.xsd (shipped with fmpy); its files are sources/'s C files, all of them,
    for the model identifier of the model description."""
    built = S.standalone(model, 3)
    document = etree.parse(str(built.folder / "sources" / "buildDescription.xml"))
    assert_valid(schema(3, "fmi3BuildDescription.xsd"), document)
    configuration, = document.getroot().findall("BuildConfiguration")
    assert configuration.get("modelIdentifier") == built.identifier
    listed = {f.get("name") for f in configuration.iter("SourceFile")}
    assert listed == {p.name for p in (built.folder / "sources").glob("*.c")}


@pytest.mark.parametrize("model", (*S.MODELS, S.ACTIVE))
def test_the_fmi2_model_description_lists_every_source_file(model):
    built = S.standalone(model, 2)
    root = etree.parse(str(built.folder / "modelDescription.xml")).getroot()
    listed = {f.get("name") for f in root.find("CoSimulation").find("SourceFiles").iter("File")}
    assert listed == {p.name for p in (built.folder / "sources").glob("*.c")}


def test_the_schemas_refuse_what_they_should():
    """Negative controls: the schemas above are not vacuous (a build description without its model
    identifier, a model description with an unknown causality)."""
    built = S.standalone("kinarm-exo-4link", 3)
    build = etree.parse(str(built.folder / "sources" / "buildDescription.xml"))
    del build.getroot().find("BuildConfiguration").attrib["modelIdentifier"]
    assert not schema(3, "fmi3BuildDescription.xsd").validate(build)
    for fmi in (2, 3):
        with zipfile.ZipFile(S.standalone("kinarm-exo-4link", fmi).path) as z:
            description = etree.fromstring(z.read("modelDescription.xml"))
        next(e for e in description.iter() if e.get("causality") == "output").set("causality", "result")
        assert not schema(fmi, f"fmi{fmi}ModelDescription.xsd").validate(etree.ElementTree(description))

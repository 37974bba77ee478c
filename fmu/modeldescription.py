"""modelDescription.xml of a plant FMU, FMI 2.0 or 3.0, from the unit's interface.

Inputs are continuous, outputs continuous and calculated, parameters exact (with their
ranges) and fixed, except the friction coefficients, which are tunable between steps. Outputs have no direct feedthrough (their dependencies are empty:
they are the plant's state, which a held input changes only over a step); their initial
values depend on every parameter.
"""

from __future__ import annotations

import datetime
from xml.etree.ElementTree import Element, SubElement, indent, tostring

import armrobot

from .unit import Variable, value_references

UNITS = {  # SI base-unit exponents
    "rad": {"rad": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "N": {"kg": "1", "m": "1", "s": "-2"}, "m": {"m": "1"}, "s": {"s": "1"}, "kg": {"kg": "1"},
    "N.m.s/rad": {"kg": "1", "m": "2", "s": "-1", "rad": "-1"},
}
LOG_CATEGORIES = {"logStatusError": "errors: refused calls, values and parameters, failed assembly",
                  "logStatusFatal": "the FMU cannot start: no Python, missing dependencies, wrong token",
                  "logStatusWarning": "warnings", "logInfo": "instantiation and initialisation"}
DEFAULT_EXPERIMENT = {"startTime": "0.0", "stopTime": "2.0", "stepSize": "0.001"}


def _text(value) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else (repr(value) if isinstance(value, float)
                                                                          else str(value))


def _header(root: Element, refs: dict[int, Variable], model_identifier: str, fmi: int, sources: list[str]) -> None:
    cosim = SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "canHandleVariableCommunicationStepSize": "true",
        "canGetAndSetFMUstate" if fmi == 2 else "canGetAndSetFMUState": "true",
        "canSerializeFMUstate" if fmi == 2 else "canSerializeFMUState": "true"})
    if fmi == 2:
        cosim.set("canNotUseMemoryManagementFunctions", "true")
        cosim.set("canInterpolateInputs", "false")
        if sources:  # FMI 3.0 lists them in sources/buildDescription.xml
            files = SubElement(cosim, "SourceFiles")
            for name in sources:
                SubElement(files, "File", {"name": name})
    used = {v.unit for v in refs.values() if v.unit} | ({"s"} if fmi == 3 else set())  # s: time
    units = SubElement(root, "UnitDefinitions")
    for u in sorted(used):
        SubElement(SubElement(units, "Unit", {"name": u}), "BaseUnit", UNITS[u])
    categories = SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        SubElement(categories, "Category", {"name": name, "description": text})
    SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)


def _attributes(v: Variable) -> dict:
    if v.causality == "output":
        return {"causality": "output", "variability": "continuous", "initial": "calculated"}
    if v.causality == "input":
        return {"causality": "input", "variability": "continuous"}
    return {"causality": "parameter", "variability": "tunable" if v.tunable else "fixed", "initial": "exact"}


def _type_attributes(v: Variable) -> dict:
    out = {}
    if v.kind == "real" and v.unit:
        out["unit"] = v.unit
    if v.low is not None:
        out.update(min=_text(float(v.low)), max=_text(float(v.high)))
    return out


def _fmi2(build: dict, refs: dict[int, Variable], model_identifier: str, sources: list[str]) -> Element:
    root = Element("fmiModelDescription", _root_attributes(build, 2))
    _header(root, refs, model_identifier, 2, sources)
    variables = SubElement(root, "ModelVariables")
    index = {}
    for k, (vr, v) in enumerate(refs.items()):
        index[v.name] = k + 1  # FMI 2.0 ModelStructure counts ScalarVariables from 1
        sv = SubElement(variables, "ScalarVariable", {"name": v.name, "valueReference": str(vr),
                                                      **({"description": v.description} if v.description else {}),
                                                      **_attributes(v)})
        typed = SubElement(sv, {"real": "Real", "boolean": "Boolean", "string": "String"}[v.kind], _type_attributes(v))
        if v.causality != "output":
            typed.set("start", _text(v.start))
    structure = SubElement(root, "ModelStructure")
    outputs = [v.name for v in refs.values() if v.causality == "output"]
    parameters = " ".join(str(index[v.name]) for v in refs.values() if v.causality == "parameter")
    node = SubElement(structure, "Outputs")
    for name in outputs:
        SubElement(node, "Unknown", {"index": str(index[name]), "dependencies": ""})
    node = SubElement(structure, "InitialUnknowns")
    kinds = " ".join(["dependent"] * len(parameters.split()))
    for name in outputs:
        SubElement(node, "Unknown", {"index": str(index[name]), "dependencies": parameters, "dependenciesKind": kinds})
    return root


def _fmi3(build: dict, refs: dict[int, Variable], model_identifier: str, sources: list[str]) -> Element:
    root = Element("fmiModelDescription", _root_attributes(build, 3))
    _header(root, refs, model_identifier, 3, sources)
    variables = SubElement(root, "ModelVariables")
    SubElement(variables, "Float64", {"name": "time", "valueReference": "0", "causality": "independent",
                                      "variability": "continuous", "description": "simulation time", "unit": "s"})
    for vr, v in refs.items():
        tag = {"real": "Float64", "boolean": "Boolean", "string": "String"}[v.kind]
        attributes = {"name": v.name, "valueReference": str(vr),
                      **({"description": v.description} if v.description else {}), **_attributes(v),
                      **_type_attributes(v)}
        node = SubElement(variables, tag, attributes)
        if v.causality != "output":
            if v.kind == "string":
                SubElement(node, "Start", {"value": v.start})
            else:
                node.set("start", _text(v.start))
    structure = SubElement(root, "ModelStructure")
    parameters = " ".join(str(vr) for vr, v in refs.items() if v.causality == "parameter")
    kinds = " ".join(["dependent"] * len(parameters.split()))
    outputs = [vr for vr, v in refs.items() if v.causality == "output"]
    for vr in outputs:
        SubElement(structure, "Output", {"valueReference": str(vr), "dependencies": ""})
    for vr in outputs:
        SubElement(structure, "InitialUnknown", {"valueReference": str(vr), "dependencies": parameters,
                                                 "dependenciesKind": kinds})
    return root


def _root_attributes(build: dict, fmi: int) -> dict:
    needs = ("standalone C, the importer needs nothing else" if build.get("runtime") == "c" else
             f"Python-hosted: the importer needs {build.get('needs', 'a Python with the dependencies of armrobot')}")
    return root_attributes(fmi, build["model_name"], build["token"], "Kinarm exoskeleton (and arm) closed-chain "
                           f"plant; {build.get('plant_check', 'plant: full (Exudyn)')}; {needs}")


def root_attributes(fmi: int, model_name: str, token: str, description: str) -> dict:
    """The fmiModelDescription attributes of an armrobot FMU (plant or controller), FMI `fmi`."""
    return {"fmiVersion": "2.0" if fmi == 2 else "3.0", "modelName": model_name,
            "guid" if fmi == 2 else "instantiationToken": token, "description": description,
            "author": "armrobot", "version": armrobot.__version__,
            "generationTool": f"armrobot {armrobot.__version__}",
            "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "variableNamingConvention": "structured",
            **({"numberOfEventIndicators": "0"} if fmi == 2 else {})}


def model_description(build: dict, model_identifier: str, sources: list[str] | None = None) -> bytes:
    """modelDescription.xml (UTF-8) of an FMU of `build` (FMI version `build["fmi"]`), whose C
    files in sources/ are `sources` (listed for FMI 2.0)."""
    root = (_fmi2 if build["fmi"] == 2 else _fmi3)(build, value_references(build), model_identifier, sources or [])
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"

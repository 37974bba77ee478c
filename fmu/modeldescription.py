"""Completing the modelDescription.xml that pythonfmu / pythonfmu3 write: units and the
full ModelStructure (outputs without direct feedthrough; initial unknowns that depend
on the parameters)."""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

UNITS = {  # SI base-unit exponents
    "rad": {"rad": "1"}, "rad/s": {"rad": "1", "s": "-1"}, "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "N": {"kg": "1", "m": "1", "s": "-2"}, "m": {"m": "1"}, "s": {"s": "1"}, "kg": {"kg": "1"},
    "N.m.s/rad": {"kg": "1", "m": "2", "s": "-1", "rad": "-1"},
}


def _unit_definitions(units: set[str]) -> Element:
    node = Element("UnitDefinitions")
    for u in sorted(units):
        unit = SubElement(node, "Unit", {"name": u})
        SubElement(unit, "BaseUnit", UNITS[u])
    return node


def complete_fmi2(root: Element, unit) -> Element:
    """Add units and InitialUnknowns (with dependencies) to an FMI 2.0 description."""
    variables = root.find("ModelVariables")
    index = {sv.get("name"): i + 1 for i, sv in enumerate(variables)}
    for sv in variables:
        v = unit.variables[sv.get("name")]
        real = sv.find("Real")
        if v.unit and real is not None:
            real.set("unit", v.unit)
    used = {v.unit for v in unit.variables.values() if v.unit}
    root.insert(list(root).index(root.find("CoSimulation")) + 1, _unit_definitions(used))
    parameters = " ".join(str(index[v.name]) for v in unit.variables.values() if v.causality == "parameter")
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    for u in outputs:
        u.set("dependencies", "")
    initial = SubElement(structure, "InitialUnknowns")
    for name, v in unit.variables.items():
        if v.causality == "output":
            SubElement(initial, "Unknown", {"index": str(index[name]), "dependencies": parameters,
                                            "dependenciesKind": " ".join(["dependent"] * len(parameters.split()))})
    return root


def complete_fmi3(root: Element, unit) -> Element:
    """Add InitialUnknowns (with dependencies) and output dependencies to an FMI 3.0 description."""
    variables = root.find("ModelVariables")
    refs = {sv.get("name"): sv.get("valueReference") for sv in variables}
    parameters = " ".join(refs[v.name] for v in unit.variables.values() if v.causality == "parameter")
    structure = root.find("ModelStructure")
    for out in structure.findall("Output"):
        out.set("dependencies", "")
    kinds = " ".join(["dependent"] * len(parameters.split()))
    for unknown in structure.findall("InitialUnknown"):
        unknown.set("dependencies", parameters)
        unknown.set("dependenciesKind", kinds)
    return root

"""Systems as SSP 1.0 files (``.ssp``: a zip with ``SystemStructure.ssd`` and the FMUs
under ``resources/``), written by :func:`write_ssp` and read by :func:`open_ssp` through
fmpy's reader (``fmpy.ssp.ssd.read_ssd``, which validates against the SSP schema).

Components: FMUs (type ``application/x-fmu-sharedlibrary``) and armrobot's Python
controllers (type ``application/x-armrobot-python``, source ``python:module:Class``; such a
system runs in armrobot's master only). Parameter values are inline ParameterBindings
(``ssv:ParameterSet``); a component's own step size and the master step are annotations
of type ``org.armrobot.cosim``; the default experiment's start and stop time are
SSP's ``DefaultExperiment``. Flat systems only: no sub-systems, signal dictionaries,
system-level connectors or transformations on connections.
"""

from __future__ import annotations

import contextlib
import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, fromstring, indent, register_namespace, tostring

from armrobot.errors import atomic_write, refuse_overwrite

from .components import Component, load
from .system import FMU, PYTHON, ComponentSpec, Connection, CosimError, System

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "armrobot": "urn:armrobot:cosim"}
FMU_TYPE, PYTHON_TYPE = "application/x-fmu-sharedlibrary", "application/x-armrobot-python"
ANNOTATION = "org.armrobot.cosim"
FIXED_DATE = (1980, 1, 1, 0, 0, 0)  # zip entries: identical bytes for identical systems
for _prefix, _uri in NS.items():
    register_namespace(_prefix, _uri)


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def _annotate(parent: Element, **attributes) -> None:
    notes = SubElement(SubElement(parent, _q("ssd:Annotations")), _q("ssc:Annotation"), {"type": ANNOTATION})
    SubElement(notes, _q("armrobot:Settings"), {k: repr(float(v)) for k, v in attributes.items()})


def _parameter(parent: Element, name: str, value) -> None:
    node = SubElement(parent, _q("ssv:Parameter"), {"name": name})
    if isinstance(value, bool):
        SubElement(node, _q("ssv:Boolean"), {"value": "true" if value else "false"})
    elif isinstance(value, int):
        SubElement(node, _q("ssv:Integer"), {"value": str(value)})
    elif isinstance(value, float):
        SubElement(node, _q("ssv:Real"), {"value": repr(value)})
    else:
        SubElement(node, _q("ssv:String"), {"value": str(value)})


def ssd(system: System, components: dict[str, Component], sources: dict[str, str]) -> bytes:
    """SystemStructure.ssd of `system` (its components loaded, their SSP sources by name)."""
    root = Element(_q("ssd:SystemStructureDescription"), {"name": system.name, "version": "1.0"})
    node = SubElement(root, _q("ssd:System"), {"name": system.name})
    elements = SubElement(node, _q("ssd:Elements"))
    units = set()
    for spec in system.components:
        comp = components[spec.name]
        element = SubElement(elements, _q("ssd:Component"), {
            "name": spec.name, "source": sources[spec.name], "type": FMU_TYPE if spec.kind == FMU else PYTHON_TYPE})
        connectors = SubElement(element, _q("ssd:Connectors"))
        for port in comp.ports.values():
            if port.causality in ("input", "output"):
                c = SubElement(connectors, _q("ssd:Connector"), {"name": port.name, "kind": port.causality})
                SubElement(c, _q(f"ssc:{port.type}"), {"unit": port.unit} if port.unit and port.type == "Real" else {})
                units |= {port.unit} if port.unit and port.type == "Real" else set()
        if spec.parameters:
            values = SubElement(SubElement(SubElement(element, _q("ssd:ParameterBindings")),
                                           _q("ssd:ParameterBinding")), _q("ssd:ParameterValues"))
            parameters = SubElement(SubElement(values, _q("ssv:ParameterSet"), {"version": "1.0",
                                                                                 "name": spec.name}),
                                    _q("ssv:Parameters"))
            for name, value in spec.parameters.items():
                _parameter(parameters, name, value)
        if spec.step_size is not None:
            _annotate(element, stepSize=spec.step_size)
    # SSP 1.0's schema wants at least one Connection in a Connections element: none without connections
    connections = SubElement(node, _q("ssd:Connections")) if system.connections else None
    for c in system.connections:
        SubElement(connections, _q("ssd:Connection"), {"startElement": c.start[0], "startConnector": c.start[1],
                                                       "endElement": c.end[0], "endConnector": c.end[1]})
    if units:
        known = _unit_definitions(components)
        node = SubElement(root, _q("ssd:Units"))
        for u in sorted(units):
            SubElement(SubElement(node, _q("ssc:Unit"), {"name": u}), _q("ssc:BaseUnit"), known.get(u, {}))
    experiment = {"startTime": repr(float(system.start_time))}
    if system.stop_time is not None:
        experiment["stopTime"] = repr(float(system.stop_time))
    node = SubElement(root, _q("ssd:DefaultExperiment"), experiment)
    if system.step_size is not None:
        _annotate(node, stepSize=system.step_size)
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def _unit_definitions(components: dict[str, Component]) -> dict[str, dict[str, str]]:
    """Unit name -> SI base-unit exponents (and factor, offset when not 1, 0), from the FMUs'
    own UnitDefinitions, else from armrobot's table (the Python controllers' units)."""
    from armrobot.fmu.controllers import EXTRA_UNITS
    from armrobot.fmu.modeldescription import UNITS

    known = {**UNITS, **EXTRA_UNITS}
    for comp in components.values():
        for unit in getattr(getattr(comp, "md", None), "unitDefinitions", None) or []:
            b = unit.baseUnit
            if b is None:
                continue
            exponents = {k: str(getattr(b, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad") if getattr(b, k)}
            exponents.update({k: repr(float(getattr(b, k))) for k, default in (("factor", 1.0), ("offset", 0.0))
                              if float(getattr(b, k)) != default})
            known[unit.name] = exponents
    return known


def write_ssp(system: System, out: str | Path, force: bool = False, folder: Path | None = None) -> Path:
    """Write `system` as an .ssp: its FMUs copied under resources/ (by component name)."""
    out = Path(out)
    refuse_overwrite(out, force)
    components, sources, files = {}, {}, {}
    try:
        for spec in system.components:
            if spec.kind == FMU:
                path = Path(spec.source) if folder is None or Path(spec.source).is_absolute() else folder / spec.source
                sources[spec.name] = f"resources/{spec.name}.fmu"
                files[sources[spec.name]] = path
            elif isinstance(spec.source, str):
                sources[spec.name] = f"python:{spec.source}"
            else:
                raise CosimError(f"component {spec.name}: a Python object cannot be written to an SSP; "
                                 "give it as module:Class with parameters")
            components[spec.name] = load(spec, folder)
        from .checks import check

        check(components, system.connections)  # a system file that cannot run is refused
        for spec in system.components:  # values checked against the FMU's modelDescription
            for name, value in spec.parameters.items() if spec.kind == FMU else ():
                try:
                    components[spec.name].checked_parameter(name, value)
                except CosimError as e:
                    raise CosimError(f"component {spec.name}: {e}") from None
        text = ssd(system, components, sources)
    finally:
        for c in components.values():
            c.close()
    with atomic_write(out) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(zipfile.ZipInfo("SystemStructure.ssd", FIXED_DATE), text, zipfile.ZIP_DEFLATED)
        for name, path in files.items():
            z.writestr(zipfile.ZipInfo(name, FIXED_DATE), path.read_bytes(), zipfile.ZIP_DEFLATED)
    return out


@contextlib.contextmanager
def open_ssp(path: str | Path):
    """The System of an .ssp (its FMUs extracted to a folder that lives as long as the context)."""
    path = Path(path)
    system = read_ssp_structure(path)
    folder = Path(tempfile.mkdtemp(prefix="armrobot-ssp-"))
    try:
        with zipfile.ZipFile(path) as z:
            for spec in system.components:
                if spec.kind == FMU:
                    name = spec.source
                    try:
                        z.extract(name, folder)
                    except KeyError:
                        raise CosimError(f"{path}: component {spec.name}: no {name} in the SSP") from None
                    spec.source = str(folder / name)
        try:
            yield system
        except CosimError as e:  # e.g. a connection to a variable a component lacks: name the file
            if str(path) in str(e):
                raise
            raise CosimError(f"{path}: {e}") from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def read_ssp_structure(path: Path) -> System:
    """Components, connections and experiment of an .ssp, through fmpy's reader (FMU sources
    stay relative to the SSP's root)."""
    from fmpy.ssp.ssd import Component as SSPComponent, read_ssd

    if not path.is_file():
        raise CosimError(f"{path}: no such SSP file")
    try:
        description = read_ssd(str(path))
        with zipfile.ZipFile(path) as z:
            root = fromstring(z.read("SystemStructure.ssd"))
    except Exception as e:  # zip, XML or schema errors, as fmpy reports them
        raise CosimError(f"{path}: not a readable SSP 1.0 file: {_reason(e)}") from None
    top = description.system
    if top.connectors or top.signalDictionaries:
        raise CosimError(f"{path}: system-level connectors and signal dictionaries are not supported")
    components = []
    for element in top.elements:
        if not isinstance(element, SSPComponent):
            raise CosimError(f"{path}: {element.name}: only flat systems of components are supported")
        components.append(_component(path, element, root))
    connections = []
    for c in top.connections:
        if c.startElement is None or c.endElement is None:
            raise CosimError(f"{path}: connection to the system's own connectors ({c.startConnector or c.endConnector})"
                             " is not supported")
        if getattr(c, "linearTransformation", None) is not None:
            raise CosimError(f"{path}: connection {c.startElement}.{c.startConnector}: transformations are not supported")
        connections.append(Connection((c.startElement, c.startConnector), (c.endElement, c.endConnector)))
    experiment = root.find("ssd:DefaultExperiment", NS)
    start = float(experiment.get("startTime", 0.0)) if experiment is not None else 0.0
    stop = experiment.get("stopTime") if experiment is not None else None
    return System(top.name or path.stem, components, connections, start, None if stop is None else float(stop),
                  _step_size(experiment))


def _reason(error: Exception) -> str:
    """The reason of a reader's error on one line: its first line, and the first detail line
    (e.g. the schema's 'ERROR (line L, column C): …') when the first only introduces it;
    XML namespaces left out."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()] or [type(error).__name__]
    text = " ".join(lines[:2]) if lines[0].endswith(":") and len(lines) > 1 else lines[0]
    return re.sub(r"\{[^}]*\}", "", text)


def _component(path: Path, element, root: Element) -> ComponentSpec:
    kind = FMU if (element.type or FMU_TYPE) == FMU_TYPE else PYTHON if element.type == PYTHON_TYPE else None
    if kind is None:
        raise CosimError(f"{path}: component {element.name}: type {element.type!r} is not supported")
    source = element.source
    if kind == PYTHON:
        if not source.startswith("python:"):
            raise CosimError(f"{path}: component {element.name}: source {source!r} is not python:module:Class")
        source = source[len("python:"):]
    parameters = {}
    for binding in element.parameterBindings:
        for parameter_set in binding.parameterValues:
            for p in parameter_set.parameters:
                parameters[p.name] = _typed(p.type, p.value)
    node = root.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{element.name}']", NS)
    return ComponentSpec(element.name, source, kind, parameters, _step_size(node))


def _step_size(node: Element | None) -> float | None:
    if node is None:
        return None
    for note in node.findall("ssd:Annotations/ssc:Annotation", NS):
        if note.get("type") == ANNOTATION:
            settings = note.find("armrobot:Settings", NS)
            if settings is not None and settings.get("stepSize"):
                return float(settings.get("stepSize"))
    return None


def _typed(kind: str, value: str):
    if kind == "Real":
        return float(value)
    if kind == "Integer":
        return int(value)
    if kind == "Boolean":
        return value.lower() in ("true", "1")
    return value

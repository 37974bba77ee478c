"""Systems as SSP files (``.ssp``: a zip with ``SystemStructure.ssd`` and the FMUs under
``resources/``), SSP 1.0 and 2.0 (both keep the ``http://ssp-standard.org/SSP1/…``
namespaces; the ``version`` attribute tells them apart), written by :func:`write_ssp` and
read by :func:`open_ssp`. An SSP 1.0 file is validated against the SSP 1.0 schema (fmpy's
copy); both versions are read by the same reader, which names the file, element and
attribute of anything it cannot use.

Components: FMUs (type ``application/x-fmu-sharedlibrary``) and armrobot's Python
controllers (type ``application/x-armrobot-python``, source ``python:module:Class``; such a
system runs in armrobot's master only, and only when the user allows its module: a file
alone never runs code). Every source resolves inside the SSP. Parameter values are
ParameterBindings, on the system and on each component, inline (``ssv:ParameterSet``) or in
``.ssv`` files, with ``prefix``, applied as SSP 2.0 §5 gives it (see :func:`_bindings`).
A component's own step size and the master step are annotations of armrobot's
(``org.armrobot.cosim``) and of libcosim's (``com.opensimulationplatform``: ``StepSizeHint``,
``FixedStepAlgorithm baseStepSize``; read when armrobot's is absent); start and stop time
are SSP's ``DefaultExperiment``. Flat systems only: no sub-systems, signal dictionaries,
system-level connectors, parameter mappings or transformations on connections.
"""

from __future__ import annotations

import contextlib
import math
import posixpath
import re
import shutil
import tempfile
import warnings
import zipfile
from pathlib import Path
from urllib.parse import unquote, urlsplit
from xml.etree.ElementTree import Element, ParseError, SubElement, fromstring, indent, register_namespace, tostring

from armrobot.errors import atomic_write, refuse_overwrite

from . import types
from .components import Component, load
from .system import CosimWarning
from .system import FMU, PYTHON, ComponentSpec, Connection, CosimError, System

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
      "armrobot": "urn:armrobot:cosim",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
VERSIONS = ("1.0", "2.0")
FMU_TYPE, PYTHON_TYPE = "application/x-fmu-sharedlibrary", "application/x-armrobot-python"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
ANNOTATION, OSP_ANNOTATION = "org.armrobot.cosim", "com.opensimulationplatform"
FIXED_DATE = (1980, 1, 1, 0, 0, 0)  # zip entries: identical bytes for identical systems
# SSP 1.0 has Real, Integer, Boolean, String, Enumeration (and Binary connectors); 2.0 every FMI 3.0 type
SSP1_TYPES = {**{k: "Real" for k in ("Real", *types.FLOAT_BITS)}, **{k: "Integer" for k in ("Integer", *types.INTEGER_RANGES)},
              "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration", "Binary": "Binary"}
SSV_TYPES = {"Real", "Integer", "Boolean", "String", "Enumeration", *types.FLOAT_BITS, *types.INTEGER_RANGES, "Binary"}
for _prefix, _uri in NS.items():
    register_namespace(_prefix, _uri)


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def _local(element: Element) -> str:
    """An element's tag without its namespace."""
    return element.tag.rpartition("}")[2]


# -- writing ------------------------------------------------------------------------------
def _annotate(parent: Element, step_size: float, osp: str) -> None:
    """armrobot's step-size annotation, and libcosim's (`osp` its element) beside it."""
    notes = SubElement(parent, _q("ssd:Annotations"))
    SubElement(SubElement(notes, _q("ssc:Annotation"), {"type": ANNOTATION}), _q("armrobot:Settings"),
               {"stepSize": repr(float(step_size))})
    osp_note = SubElement(notes, _q("ssc:Annotation"), {"type": OSP_ANNOTATION})
    if osp == "StepSizeHint":
        SubElement(osp_note, _q("osp:StepSizeHint"), {"value": repr(float(step_size))})
    else:
        SubElement(SubElement(osp_note, _q("osp:Algorithm")), _q("osp:FixedStepAlgorithm"),
                   {"baseStepSize": repr(float(step_size))})


def _ssp_type(kind: str, version: str) -> str:
    """The SSP element name (ssc: connector type, ssv: parameter type) of FMI type `kind`."""
    return SSP1_TYPES[kind] if version == "1.0" else kind


def _parameter(parent: Element, name: str, value, kind: str | None, version: str, where: str, items=()) -> None:
    """An ssv:Parameter of a variable of FMI type `kind` (None: from the Python value's type)."""
    if kind is None:
        kind = ("Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int) else
                "Real" if isinstance(value, float) else "String")
    element = "Real" if kind in types.FLOAT_BITS and version == "1.0" else _ssp_type(kind, version)
    if version == "1.0" and kind == "Binary":
        raise CosimError(f"{where}: a Binary parameter needs SSP 2.0 (--ssp-version 2.0)")
    typed = types.checked(kind, value, where, dict(items))
    if element == "Integer" and not -2**31 <= typed < 2**31:
        raise CosimError(f"{where}: {value!r} does not fit SSP 1.0's 32-bit ssv:Integer (--ssp-version 2.0 "
                         f"writes it as ssv:{kind})")
    if isinstance(typed, bool):
        text = "true" if typed else "false"
    elif element == "Enumeration":
        text = next((n for n, v in items if v == typed), str(typed))
    else:
        text = types.text(typed)
    SubElement(SubElement(parent, _q("ssv:Parameter"), {"name": name}), _q(f"ssv:{element}"), {"value": text})


def ssd(system: System, components: dict[str, Component], sources: dict[str, str], version: str = "1.0") -> bytes:
    """SystemStructure.ssd of `system` (its components loaded, their SSP sources by name) in SSP `version`."""
    root = Element(_q("ssd:SystemStructureDescription"), {"name": system.name, "version": version})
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
                unit = port.unit if port.unit and types.is_float(port.type) else ""
                SubElement(c, _q(f"ssc:{_ssp_type(port.type, version)}"), {"unit": unit} if unit else {})
                units |= {unit} if unit else set()
        if spec.parameters:
            values = SubElement(SubElement(SubElement(element, _q("ssd:ParameterBindings")),
                                           _q("ssd:ParameterBinding")), _q("ssd:ParameterValues"))
            parameters = SubElement(SubElement(values, _q("ssv:ParameterSet"), {"version": version, "name": spec.name}),
                                    _q("ssv:Parameters"))
            for name, value in spec.parameters.items():
                port = comp.ports.get(name) if spec.kind == FMU else None
                _parameter(parameters, name, value, port.type if port else None, version,
                           f"component {spec.name}: parameter {name}", port.items if port else ())
        if spec.step_size is not None:
            _annotate(element, spec.step_size, "StepSizeHint")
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
        _annotate(node, system.step_size, "FixedStepAlgorithm")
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


def write_ssp(system: System, out: str | Path, force: bool = False, folder: Path | None = None,
              version: str = "1.0") -> Path:
    """Write `system` as an .ssp of SSP `version` (1.0 or 2.0): its FMUs copied under
    resources/ (by component name), each parameter value as the ssv type of its variable."""
    if version not in VERSIONS:
        raise CosimError(f"--ssp-version {version!r}: expected {' or '.join(VERSIONS)}")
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

        bound = {(s.name, p) for s in system.components for p in s.parameters}
        _, notes = check(components, system.connections, bound)  # a system file that cannot run is refused
        for note in notes:
            warnings.warn(f"system {system.name}: {note}", CosimWarning, stacklevel=2)
        for spec in system.components:  # values checked against the FMU's modelDescription
            for name, value in spec.parameters.items() if spec.kind == FMU else ():
                try:
                    components[spec.name].checked_parameter(name, value)
                except CosimError as e:
                    raise CosimError(f"component {spec.name}: {e}") from None
        text = ssd(system, components, sources, version)
    finally:
        for c in components.values():
            c.close()
    with atomic_write(out) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(zipfile.ZipInfo("SystemStructure.ssd", FIXED_DATE), text, zipfile.ZIP_DEFLATED)
        for name, path in files.items():
            z.writestr(zipfile.ZipInfo(name, FIXED_DATE), path.read_bytes(), zipfile.ZIP_DEFLATED)
    return out


# -- reading ------------------------------------------------------------------------------
@contextlib.contextmanager
def open_ssp(path: str | Path, allow_python=()):
    """The System of an .ssp (its FMUs extracted to a folder that lives as long as the context).
    `allow_python`: the modules (and their submodules) whose Python components may be loaded;
    any other Python component is refused, naming it."""
    path = Path(path)
    folder = Path(tempfile.mkdtemp(prefix="armrobot-ssp-"))
    try:
        system = read_ssp_structure(path, allow_python, folder)
        try:
            yield system
        except CosimError as e:  # e.g. a connection to a variable a component lacks: name the file
            if str(path) in str(e):
                raise
            raise CosimError(f"{path}: {e}") from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def read_ssp_structure(path: Path, allow_python=(), folder: Path | None = None) -> System:
    """Components, connections, parameter values and experiment of an .ssp; with `folder`, each
    FMU is extracted there and its source is the extracted file's path (else the source stays
    the SSP member's name)."""
    path = Path(path)
    if not path.is_file():
        raise CosimError(f"{path}: no such SSP file")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as e:
        raise CosimError(f"{path}: not a readable SSP file: {e}") from None
    with archive:
        return _Reader(path, archive, tuple(allow_python), folder).system()


class _Reader:
    """One SSP file read (see :func:`read_ssp_structure`)."""

    def __init__(self, path: Path, archive: zipfile.ZipFile, allow_python: tuple, folder: Path | None):
        self.path, self.zip, self.allow, self.folder = path, archive, allow_python, folder
        self.members = set(archive.namelist())

    def fail(self, message: str) -> CosimError:
        return CosimError(f"{self.path}: {message}")

    def system(self) -> System:
        root = self.parse("SystemStructure.ssd")
        if root.tag != _q("ssd:SystemStructureDescription"):
            raise self.fail(f"SystemStructure.ssd: the root element is {_local(root)!r}, not an SSP "
                            "ssd:SystemStructureDescription (namespace http://ssp-standard.org/SSP1/…)")
        self.version = root.get("version", "")
        if self.version not in VERSIONS and not re.fullmatch(r"1[.][0-9]+(-.*)?", self.version):
            raise self.fail(f"SystemStructure.ssd: SSP version {self.version!r} is not supported (1.0 or 2.0)")
        if self.version.startswith("1"):
            self.validate(root, "SystemStructureDescription.xsd")
        top = root.find("ssd:System", NS)
        if top is None:
            raise self.fail("SystemStructure.ssd: no ssd:System element")
        if top.find("ssd:Connectors", NS) is not None and len(top.find("ssd:Connectors", NS)):
            raise self.fail("system-level connectors and signal dictionaries are not supported")
        if top.find("ssd:SignalDictionaries", NS) is not None:
            raise self.fail("system-level connectors and signal dictionaries are not supported")
        components, elements = [], {}
        for element in top.find("ssd:Elements", NS) if top.find("ssd:Elements", NS) is not None else ():
            name = self.attribute(element, "name")
            if _local(element) != "Component":
                raise self.fail(f"{name}: only flat systems of components are supported (not a {_local(element)})")
            elements[name] = element
            components.append(self.component(len(components), name, element))
        parameters = _bindings(self, top, components, elements)
        for spec in components:
            spec.parameters = parameters.get(spec.name, {})
        experiment = root.find("ssd:DefaultExperiment", NS)
        start = self.number(experiment, "startTime", "ssd:DefaultExperiment") if experiment is not None else None
        stop = self.number(experiment, "stopTime", "ssd:DefaultExperiment") if experiment is not None else None
        return System(top.get("name") or self.path.stem, components, self.connections(top),
                      0.0 if start is None else start, stop, self.step_size(experiment, "ssd:DefaultExperiment"))

    # -- XML ----------------------------------------------------------------------------
    def parse(self, member: str, within: zipfile.ZipFile | None = None, what: str | None = None) -> Element:
        what = what or member
        try:
            data = (within or self.zip).read(member)
        except KeyError:
            raise self.fail(f"no {what} in the SSP") from None
        try:
            return fromstring(data)
        except ParseError as e:
            raise self.fail(f"not a readable SSP {self.version_or('')}file: {what}: {e}") from None

    def version_or(self, default: str) -> str:
        version = getattr(self, "version", None)
        return f"{version} " if version else default

    def validate(self, root: Element, schema: str, what: str = "SystemStructure.ssd") -> None:
        """An SSP 1.0 document against the SSP 1.0 schema (fmpy's copy), errors on one line."""
        from fmpy.ssp.ssd import validate_tree
        from lxml import etree

        try:
            validate_tree(etree.fromstring(tostring(root)), schema)
        except Exception as e:
            reason = _reason(e).replace("Failed to validate SystemStructure.ssd", f"Failed to validate {what}")
            raise self.fail(f"not a readable SSP 1.0 file: {reason}") from None

    def attribute(self, element: Element, name: str, where: str | None = None) -> str:
        value = element.get(name)
        if value is None:
            raise self.fail(f"{where or 'ssd:' + _local(element)}: no {name} attribute")
        return value

    def number(self, element: Element, name: str, where: str) -> float | None:
        text = element.get(name)
        if text is None:
            return None
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise self.fail(f"{where}: {name} {text!r} is not a number")
        return value

    # -- components ---------------------------------------------------------------------
    def component(self, index: int, name: str, element: Element) -> ComponentSpec:
        kind = element.get("type") or FMU_TYPE
        where = f"component {name}"
        if kind not in (FMU_TYPE, PYTHON_TYPE):
            raise self.fail(f"{where}: type {kind!r} is not supported")
        if element.get("implementation") == "ModelExchange":
            raise self.fail(f"{where}: implementation ModelExchange is not supported (co-simulation FMUs only)")
        source = self.attribute(element, "source", where)
        step = self.step_size(element, where)
        if kind == PYTHON_TYPE:
            return ComponentSpec(name, self.python_source(where, source), PYTHON, {}, step)
        member = self.member(source, where)
        if self.folder is not None:
            target = self.folder / str(index) / posixpath.basename(member)
            target.parent.mkdir(parents=True)
            target.write_bytes(self.zip.read(member))
            member = str(target)
        return ComponentSpec(name, member, FMU, {}, step)

    def python_source(self, where: str, source: str) -> str:
        """`source` without its ``python:``, when its module is one the user allowed."""
        if not source.startswith("python:"):
            raise self.fail(f"{where}: source {source!r} is not python:module:Class")
        target = source[len("python:"):]
        module = target.partition(":")[0]
        if not any(module == m or module.startswith(m + ".") for m in self.allow):
            raise self.fail(f"{where}: Python source {target!r} is not allowed: an SSP file alone never runs code; "
                            f"if you trust this file, allow its module with --allow-python {module} "
                            f"(API: allow_python=[{module!r}])")
        return target

    def member(self, source: str, where: str, base: str = "", within: set | None = None) -> str:
        """The zip member a relative URI `source` names (relative to folder `base` of the SSP, or
        of an FMU's zip whose members are `within`); anything that resolves outside is refused."""
        parts = urlsplit(source)
        relative = unquote(parts.path)
        outside = bool(parts.scheme or parts.netloc or relative.startswith("/") or "\\" in relative)
        segments: list[str] = []
        for segment in posixpath.join(base, relative).split("/"):
            if segment == "..":
                outside = outside or not segments
                segments = segments[:-1]
            elif segment not in ("", "."):
                segments.append(segment)
        if outside:
            raise self.fail(f"{where}: source {source!r} resolves outside the SSP (its sources must be inside it)")
        name = "/".join(segments)
        if name not in (self.members if within is None else within):
            raise self.fail(f"{where}: no {source} in the {'SSP' if within is None else 'component FMU'}")
        return name

    def step_size(self, node: Element | None, where: str) -> float | None:
        """A step size of armrobot's annotation, else of libcosim's (s)."""
        if node is None:
            return None
        found = {}
        for note in node.findall("ssd:Annotations/ssc:Annotation", NS):
            if note.get("type") == ANNOTATION:
                settings = note.find("armrobot:Settings", NS)
                found.setdefault("armrobot", (settings, "stepSize"))
            elif note.get("type") == OSP_ANNOTATION:
                hint = note.find("osp:StepSizeHint", NS)
                algorithm = note.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
                found.setdefault("osp", (hint, "value") if hint is not None else (algorithm, "baseStepSize"))
        for key in ("armrobot", "osp"):
            element, attribute = found.get(key, (None, None))
            if element is not None and element.get(attribute):
                value = self.number(element, attribute, f"{where}: annotation {ANNOTATION if key == 'armrobot' else OSP_ANNOTATION}")
                if value <= 0:
                    raise self.fail(f"{where}: step size {value!r} must be a positive number of seconds")
                return value
        return None

    # -- connections ------------------------------------------------------------------------
    def connections(self, top: Element) -> list[Connection]:
        out = []
        node = top.find("ssd:Connections", NS)
        for c in node if node is not None else ():
            start, end = c.get("startElement"), c.get("endElement")
            start_connector = self.attribute(c, "startConnector")
            end_connector = self.attribute(c, "endConnector")
            if start is None or end is None:
                raise self.fail(f"connection to the system's own connectors ({start_connector or end_connector})"
                                " is not supported")
            if len(c) and any(_local(child) not in ("ConnectionGeometry", "Annotations") for child in c):
                raise self.fail(f"connection {start}.{start_connector}: transformations are not supported")
            out.append(Connection((start, start_connector), (end, end_connector)))
        return out


def _bindings(reader: _Reader, top: Element, components: list[ComponentSpec],
              elements: dict[str, Element]) -> dict[str, dict]:
    """Each component's parameter values from the ParameterBindings of the SSP (SSP 2.0 §5.3.5):
    the component's own bindings, then the system's (a higher level takes precedence); within
    one level a later binding wins over an earlier one. A binding's names get its `prefix`
    first; a system-level name is ``<component>.<variable>``. A name that matches no component
    is ignored, as the standard says (one that names no variable of an FMU is reported when
    the run loads it)."""
    out: dict[str, dict] = {spec.name: {} for spec in components}
    for spec in components:
        for name, value in _binding_values(reader, elements[spec.name], f"component {spec.name}", spec):
            out[spec.name][name] = value
    for name, value in _binding_values(reader, top, "system"):
        component, dot, variable = name.partition(".")
        if dot and component in out:
            out[component][variable] = value
    return out


def _binding_values(reader: _Reader, node: Element, where: str, spec: ComponentSpec | None = None):
    """(name, value) of every parameter of `node`'s ParameterBindings, in document order, each
    name with its binding's prefix."""
    bindings = node.find("ssd:ParameterBindings", NS)
    for k, binding in enumerate(bindings if bindings is not None else (), start=1):
        here = f"{where}: ParameterBinding {k}"
        if (binding.get("type") or PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            raise reader.fail(f"{here}: type {binding.get('type')!r} is not supported ({PARAMETER_SET_TYPE} only)")
        if binding.find("ssd:ParameterMapping", NS) is not None:
            raise reader.fail(f"{here}: parameter mappings are not supported")
        source, inline = binding.get("source"), binding.find("ssd:ParameterValues", NS)
        if source is not None and inline is not None:
            raise reader.fail(f"{here}: both a source and inline ParameterValues")
        if source is not None:
            parameter_set, what = _ssv_file(reader, binding, source, here, spec)
        else:
            parameter_set = inline.find("ssv:ParameterSet", NS) if inline is not None else None
            what = here
            if parameter_set is None:
                raise reader.fail(f"{here}: no source and no inline ssv:ParameterSet")
        prefix = binding.get("prefix") or ""
        for name, value in _parameter_values(reader, parameter_set, what):
            yield prefix + name, value


def _ssv_file(reader: _Reader, binding: Element, source: str, where: str, spec: ComponentSpec | None):
    """The ssv:ParameterSet of a binding's `source` (an .ssv in the SSP, or inside the component's
    FMU when its sourceBase is ``component``), and how to name it in messages."""
    if binding.get("sourceBase") == "component":
        if spec is None or spec.kind != FMU:
            raise reader.fail(f"{where}: sourceBase 'component' needs an FMU component")
        with zipfile.ZipFile(spec.source if reader.folder is not None else reader.zip.open(spec.source)) as fmu:
            member = reader.member(source, where, within=set(fmu.namelist()))
            root = reader.parse(member, fmu, f"{source} (in the component's FMU)")
    else:
        member = reader.member(source, where)
        root = reader.parse(member)
    if root.tag != _q("ssv:ParameterSet"):
        raise reader.fail(f"{member}: the root element is {_local(root)!r}, not ssv:ParameterSet")
    if (root.get("version") or "").startswith("1"):
        reader.validate(root, "SystemStructureParameterValues.xsd", member)
    return root, member


def _parameter_values(reader: _Reader, parameter_set: Element, where: str):
    """(name, Python value) of each ssv:Parameter: Real / Float… as float, Integer / Int… as int
    (within its type's range), Boolean, String, Enumeration (its item name), Binary (bytes)."""
    node = parameter_set.find("ssv:Parameters", NS)
    for p in node if node is not None else ():
        name = reader.attribute(p, "name", f"{where}: ssv:Parameter")
        typed = [child for child in p if _local(child) in SSV_TYPES]
        if any(_local(child) == "Dimension" for child in p) or any(len(child) for child in typed):
            raise reader.fail(f"{where}: parameter {name}: array parameters are not supported")
        if len(typed) != 1:
            raise reader.fail(f"{where}: parameter {name}: expected one value element (ssv:Real, ssv:Integer, …)")
        kind, text = _local(typed[0]), reader.attribute(typed[0], "value", f"{where}: parameter {name}")
        if kind == "Enumeration":
            yield name, text
        else:
            yield name, types.checked(kind, text, f"{where}: parameter {name}: ssv:{kind} value")


def _reason(error: Exception) -> str:
    """The reason of a reader's error on one line: its first line, and the first detail line
    (e.g. the schema's 'ERROR (line L, column C): …') when the first only introduces it;
    XML namespaces left out."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()] or [type(error).__name__]
    text = " ".join(lines[:2]) if lines[0].endswith(":") and len(lines) > 1 else lines[0]
    return re.sub(r"\{[^}]*\}", "", text)

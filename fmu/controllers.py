"""Controller FMUs (FMI 2.0 / 3.0 co-simulation) from armrobot's Python controllers.

Each kind — `passive`, `torque-replay`, `share`, `pd`, `assist-as-needed` — is one of
the Python controllers of :mod:`armrobot.controllers` packed with the same C core
(``fmu/native/controllers``: the laws in ``controller.c``, the FMI functions in
``fmi2.c`` / ``fmi3.c``) and a generated ``config.c`` that holds the controller's
variables, parameters and tables (reference, torques, RBF grid). The binary is compiled
with the system C compiler (``cc``) against the FMI headers that ship with fmpy and needs
no Python; the FMU also carries its C sources (``sources/``, listed in ``SourceFiles`` for
FMI 2.0 and in ``sources/buildDescription.xml`` for FMI 3.0) so that a tool can rebuild it
for another platform.

Outputs (``….tau``, N·m) are computed from the current inputs and time (direct
feedthrough: declared as dependencies in the ModelStructure); doStep advances the time
and the adaptive weights of assist-as-needed.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

import numpy as np

import armrobot
from armrobot.errors import ArmrobotError, atomic_write, refuse_overwrite

from .builder import _model_identifier, _platform_folder
from .modeldescription import UNITS, root_attributes

NATIVE = Path(__file__).resolve().parent / "native" / "controllers"
CORE_FILES = ("controller.h", "controller.c")
KINDS = {"passive": 0, "torque-replay": 1, "share": 1, "pd": 2, "assist-as-needed": 3}
EXTRA_UNITS = {"N.m/rad": {"kg": "1", "m": "2", "s": "-2", "rad": "-1"}, "1/s": {"s": "-1"}, "1": {}}
PARAMETERS = {  # name: unit, low, high, description
    "kp": ("N.m/rad", 0.0, 1e4, "position gain"),
    "kd": ("N.m.s/rad", 0.0, 1e3, "rate gain (assist-as-needed: K_D on the sliding variable)"),
    "share": ("1", 0.0, 1.0, "factor on the arm's torques (arm.… outputs)"),
    "lam": ("1/s", 0.0, 1e3, "sliding-variable bandwidth lambda: s = de/dt + lambda e"),
    "gain": ("N.m/rad", 0.0, 1e6, "adaptation gain Gamma"),
    "forgetting": ("s", 1e-3, 1e6, "forgetting time constant tau_f of the adaptive weights"),
    "delay": ("s", -1.0, 1.0, "the table is played this much later (h/2: each step's mean before a plant)"),
}


@dataclass(frozen=True)
class Var:
    """One variable of a controller FMU (value reference = position + 1)."""

    name: str
    causality: str  # input, output, parameter
    unit: str
    start: float = 0.0
    low: float | None = None
    high: float | None = None
    description: str = ""


def interface(controller) -> list[Var]:
    """The variables of a controller's FMU: its inputs, outputs and parameters, by name."""
    from armrobot.controllers.base import default_unit

    out = [Var(n, "input", default_unit(n), description="measured") for n in controller.inputs]
    out += [Var(n, "output", default_unit(n), description="commanded torque") for n in controller.outputs]
    for name, value in controller.parameters.items():
        unit, low, high, text = PARAMETERS[name]
        if not low <= value <= high:
            raise ArmrobotError(f"build-controller-fmu: parameter {name} = {value!r} is outside [{low:g}, {high:g}] {unit}")
        out.append(Var(name, "parameter", unit, float(value), low, high, text))
    return out


def _columns(controller, channels: list[str]) -> dict[str, np.ndarray]:
    """The tables of the C core: times and channel-major Q (phi ref), W (w ref), U (torque / feedforward)."""
    table = getattr(controller, "table", None)
    if table is None:
        return {"T": np.zeros(1), "Q": np.zeros(len(channels)), "W": np.zeros(len(channels)),
                "U": np.zeros(len(channels))}
    n = table.times.size
    zero = np.zeros(n)

    def column(name: str) -> np.ndarray:
        return table.columns.get(name, zero)

    replay = controller.kind in ("torque-replay", "share")
    return {"T": table.times,
            "Q": np.concatenate([zero if replay else column(f"{c}.phi") for c in channels]),
            "W": np.concatenate([zero if replay else column(f"{c}.w") for c in channels]),
            "U": np.concatenate([column(f"{c}.tau") for c in channels])}


def _c_array(ctype: str, name: str, values) -> str:
    items = [repr(float(v)) if ctype == "double" else str(v) for v in values] or ["0"]
    body = ",\n    ".join(", ".join(items[k:k + 6]) for k in range(0, len(items), 6))
    return f"const {ctype} {name}[] = {{\n    {body}\n}};\n"


def config_source(controller, variables: list[Var], token: str) -> str:
    """config.c: the generated configuration of the C core for `controller`."""
    vr = {v.name: k + 1 for k, v in enumerate(variables)}
    channels = [n[: -len(".tau")] for n in controller.outputs]
    tables = _columns(controller, channels)
    centres = getattr(controller, "centres", np.zeros((0, len(channels))))
    widths = getattr(controller, "widths", np.ones(len(channels)))
    share = "share" in controller.parameters
    huge = 1e308  # stands for "no bound" (inputs and outputs)
    lines = [f"/* Generated by armrobot {armrobot.__version__} for a `{controller.kind}` controller FMU. */",
             '#include "controller.h"', "",
             f"const int KIND = {KINDS[controller.kind]}, N_CH = {len(channels)}, N_VARS = {len(variables)}, "
             f"N_SAMPLES = {tables['T'].size}, N_RBF = {len(centres)};",
             f"const char *const TOKEN = {json.dumps(token)};",
             f"const char CAUSALITY[] = {json.dumps(' ' + ''.join(v.causality[0] for v in variables))};",
             "const char *const NAMES[] = {\"time\", " + ", ".join(json.dumps(v.name) for v in variables) + "};",
             _c_array("double", "START", [0.0] + [v.start for v in variables]),
             _c_array("double", "LOW", [-huge] + [-huge if v.low is None else v.low for v in variables]),
             _c_array("double", "HIGH", [huge] + [huge if v.high is None else v.high for v in variables]),
             _c_array("int", "VR_PHI", [vr.get(f"{c}.phi", 0) for c in channels]),
             _c_array("int", "VR_W", [vr.get(f"{c}.w", 0) for c in channels]),
             _c_array("int", "VR_TAU", [vr[f"{c}.tau"] for c in channels]),
             _c_array("int", "VR_CHANNEL_GAIN", [vr["share"] if share and c.startswith("arm.") else 0
                                                 for c in channels]),
             "const int " + ", ".join(f"VR_{p.upper()} = {vr.get(p, 0)}"
                                      for p in ("kp", "kd", "lam", "gain", "forgetting", "delay")) + ";"]
    lines += [_c_array("double", f"TABLE_{k}", v) for k, v in tables.items()]
    lines += [_c_array("double", "RBF_CENTRES", np.asarray(centres).ravel()),
              _c_array("double", "RBF_WIDTHS", np.asarray(widths).ravel())]
    return "\n".join(lines) + "\n"


def _units(variables: list[Var]) -> dict[str, dict]:
    known = {**UNITS, **EXTRA_UNITS}
    return {u: known[u] for u in sorted({v.unit for v in variables if v.unit} | {"s"})}


def model_description(controller, variables: list[Var], fmi: int, identifier: str, token: str,
                      sources: list[str]) -> bytes:
    """modelDescription.xml of a controller FMU (FMI `fmi`); outputs depend on every input."""
    root = Element("fmiModelDescription", root_attributes(
        fmi, f"armrobot {controller.kind} controller", token,
        f"armrobot {controller.kind} controller (C, no Python needed)"))
    state = "canGetAndSetFMUstate" if fmi == 2 else "canGetAndSetFMUState"
    cosim = SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier, "canHandleVariableCommunicationStepSize": "true", state: "true",
        "canSerializeFMUstate" if fmi == 2 else "canSerializeFMUState": "true"})
    if fmi == 2:
        cosim.set("canNotUseMemoryManagementFunctions", "true")
        files = SubElement(cosim, "SourceFiles")
        for name in sources:
            if name.endswith(".c"):
                SubElement(files, "File", {"name": name})
    units = SubElement(root, "UnitDefinitions")
    for name, base in _units(variables).items():
        SubElement(SubElement(units, "Unit", {"name": name}), "BaseUnit", base)
    SubElement(SubElement(root, "LogCategories"), "Category",
               {"name": "logStatusError", "description": "refused calls and values"})
    variables_node = SubElement(root, "ModelVariables")
    if fmi == 3:
        SubElement(variables_node, "Float64", {"name": "time", "valueReference": "0", "causality": "independent",
                                               "variability": "continuous", "unit": "s"})
    for k, v in enumerate(variables):
        attributes = {"name": v.name, "valueReference": str(k + 1), "description": v.description,
                      "causality": v.causality,
                      "variability": "fixed" if v.causality == "parameter" else "continuous"}
        if v.causality == "parameter":
            attributes["initial"] = "exact"
        typed = {"unit": v.unit} if v.unit else {}
        if v.low is not None:
            typed.update(min=repr(v.low), max=repr(v.high))
        if v.causality != "output":
            typed["start"] = repr(v.start)
        if fmi == 2:
            SubElement(SubElement(variables_node, "ScalarVariable", attributes), "Real", typed)
        else:
            SubElement(variables_node, "Float64", {**attributes, **typed})
    inputs = [k + 1 for k, v in enumerate(variables) if v.causality == "input"]
    outputs = [k + 1 for k, v in enumerate(variables) if v.causality == "output"]
    structure = SubElement(root, "ModelStructure")
    parameters = [k + 1 for k, v in enumerate(variables) if v.causality == "parameter"]
    # FMI 2.0 indices equal the value references here (1-based, in order)
    for section, known in (("Outputs", inputs), ("InitialUnknowns", inputs + parameters)):
        attributes = {"dependencies": " ".join(map(str, known)), "dependenciesKind": " ".join(["dependent"] * len(known))}
        if fmi == 2:
            node = SubElement(structure, section)
            for o in outputs:
                SubElement(node, "Unknown", {"index": str(o), **attributes})
        else:
            for o in outputs:
                SubElement(structure, section[:-1], {"valueReference": str(o), **attributes})
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def build_description(identifier: str, sources: list[str]) -> bytes:
    """sources/buildDescription.xml (FMI 3.0): one C99 source file set, linked with libm."""
    root = Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = SubElement(root, "BuildConfiguration", {"modelIdentifier": identifier})
    files = SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in sources:
        if name.endswith(".c"):
            SubElement(files, "SourceFile", {"name": name})
    SubElement(config, "Library", {"name": "m"})
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def fmi_headers() -> Path:
    """The FMI 2.0 / 3.0 headers that ship with fmpy."""
    import fmpy

    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise ArmrobotError(f"build-controller-fmu: the FMI headers are missing from fmpy ({folder})")
    return folder


def compile_binary(sources: Path, files: list[str], out: Path) -> None:
    """Compile the C sources in `sources` into the shared library `out` with the system compiler."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise ArmrobotError("build-controller-fmu: no C compiler (cc) on this machine")
    command = [cc, "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-fvisibility=hidden", "-Wl,--no-undefined", f"-I{fmi_headers()}",
               f"-I{sources}", *[str(sources / f) for f in files if f.endswith(".c")], "-lm", "-o", str(out)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise ArmrobotError(f"build-controller-fmu: the C compiler failed: {done.stderr.strip().splitlines()[-1:]}")


def build_controller_fmu(controller, out: str | Path, fmi: int = 2, force: bool = False) -> Path:
    """Write a controller FMU of `controller` (one of armrobot.controllers' kinds) to `out`."""
    out = Path(out)
    if fmi not in (2, 3):
        raise ArmrobotError(f"build-controller-fmu: --fmi must be 2 or 3, not {fmi!r}")
    if getattr(controller, "kind", None) not in KINDS:
        raise ArmrobotError(f"build-controller-fmu: {type(controller).__name__} is not a controller kind "
                            f"armrobot can build ({', '.join(KINDS)})")
    refuse_overwrite(out, force)
    variables = interface(controller)
    token = "{" + str(uuid.uuid4()) + "}"
    identifier = _model_identifier(out)
    platform_folder = _platform_folder(fmi)
    sources = [*CORE_FILES, f"fmi{fmi}.c", "config.c"]
    with tempfile.TemporaryDirectory() as tmp:
        staged = Path(tmp)
        for name in (*CORE_FILES, f"fmi{fmi}.c"):
            shutil.copy(NATIVE / name, staged / name)
        (staged / "config.c").write_text(config_source(controller, variables, token))
        compile_binary(staged, sources, staged / f"{identifier}.so")
        with atomic_write(out) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as fmu:
            fmu.writestr("modelDescription.xml", model_description(controller, variables, fmi, identifier, token, sources))
            fmu.write(staged / f"{identifier}.so", f"{platform_folder}/{identifier}.so")
            for name in sources:
                fmu.write(staged / name, f"sources/{name}")
            if fmi == 3:
                fmu.writestr("sources/buildDescription.xml", build_description(identifier, sources))
    return out

"""Standalone plant FMUs for the importer, validator and fuzz tests (tests/test_standalone_*.py):
built once per test session for this machine only (``platforms="host"``), unpacked, with their
variables; the experiment every importer runs and fmpy's run of it, the reference; compiling
the C programs of tests/native.
"""

from __future__ import annotations

import atexit
import functools
import json
import math
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from armrobot.fmu.archive import fmi_headers
from armrobot.fmu.builder import build_fmu

from . import fmpy_run

NATIVE = Path(__file__).resolve().parent / "native"
SHARED_TOOLS = Path(__file__).resolve().parents[1].parent.parent / "shared" / "tools"
if not SHARED_TOOLS.is_dir():
    SHARED_TOOLS = Path("/work/shared/tools")
OMSIMULATOR = SHARED_TOOLS / "omsimulator"
# the four bundled models: each robot alone and with the passive arm (the model's default)
MODELS = ("kinarm-exo-4link", "kinarm-exo-4link+arm", "kinarm-exo", "kinarm-exo+arm")
ACTIVE = "kinarm-exo-4link+arm:active"  # the arm driven by its own torque inputs as well
H, STEPS = 1e-3, 400
# a start rate and friction on, so that the robot alone moves and every force term works
PARAMETERS = {"robot.shoulder.w_start": 0.4, "robot.friction.enabled": True}

_session = Path(tempfile.mkdtemp(prefix="armrobot-standalone-"))
atexit.register(shutil.rmtree, _session, ignore_errors=True)


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    kind: str  # r (Real / Float64), b (Boolean), s (String)
    causality: str  # input, output, parameter, independent
    start: str | None
    low: float | None
    high: float | None


@dataclass(frozen=True)
class Built:
    model: str
    fmi: int
    path: Path  # the .fmu
    folder: Path  # unpacked
    token: str
    identifier: str
    variables: tuple[Variable, ...]

    @property
    def binary(self) -> Path:
        return self.folder / "binaries" / ("linux64" if self.fmi == 2 else "x86_64-linux") / f"{self.identifier}.so"

    @property
    def resources(self) -> Path:
        return self.folder / "resources"

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.variables if v.causality == causality]

    def vr(self, name: str) -> int:
        return next(v.vr for v in self.variables if v.name == name)


def _number(text) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


@functools.lru_cache(maxsize=None)
def standalone(model: str, fmi: int) -> Built:
    """The standalone FMU of bundled `model` (FMI `fmi`), built once per session; ``MODEL:active``
    is the model with the arm driven by its torque inputs (--arm active)."""
    from fmpy import read_model_description

    name = f"{model.replace('+', '_').replace(':', '_')}-fmi{fmi}"
    robot, _, arm = model.partition(":")
    path = build_fmu(robot, _session / f"{name}.fmu", fmi=fmi, platforms="host", arm=arm or None)
    folder = _session / name
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    md = read_model_description(str(path))
    kinds = {"Real": "r", "Float64": "r", "Boolean": "b", "String": "s"}
    variables = tuple(Variable(v.name, v.valueReference, kinds[v.type], v.causality,
                               None if v.start is None else str(v.start), _number(v.min), _number(v.max))
                      for v in md.modelVariables)
    return Built(model, fmi, path, folder, md.guid, md.coSimulation.modelIdentifier, variables)


def torques(inputs: list[str], steps: int = STEPS) -> list[list[float]]:
    """The inputs of each step: sinusoids of a few tenths of a newton metre, held over the step."""
    rows = []
    for k in range(steps):
        t = k * H
        rows.append([(0.3 if i % 2 == 0 else 0.1) * (math.sin if i % 2 == 0 else math.cos)(2 * math.pi * (t + 0.1 * i))
                     for i in range(len(inputs))])
    return rows


def experiment(built: Built, steps: int = STEPS, clock: str = "multiples", driven: bool = True) -> dict:
    """The experiment of tests/fmpy_run.py for `built`: every output read at every step; `driven`:
    PARAMETERS set and every input driven by :func:`torques`, else the FMU's start values and no
    input (as an importer runs an FMU alone)."""
    inputs = built.names("input")
    table = torques(inputs, steps) if driven else [[0.0] * len(inputs)] * steps
    return {"step": H, "steps": steps, "parameters": dict(PARAMETERS) if driven else {}, "inputs": inputs,
            "table": [[x.hex() for x in row] for row in table], "outputs": built.names("output"), "clock": clock}


def write_experiment(built: Built, exp: dict, path: Path) -> Path:
    """The experiment as the C drivers read it (tests/native/experiment.h): one item a line."""
    lines = [f"step {exp['step'].hex()}", f"steps {exp['steps']}"]
    for name, value in exp["parameters"].items():
        kind = "bool" if isinstance(value, bool) else "real"
        lines.append(f"{kind} {name} {built.vr(name)} {int(value) if kind == 'bool' else float(value).hex()}")
    lines += [f"input {n} {built.vr(n)}" for n in exp["inputs"]]
    lines += [f"output {n} {built.vr(n)}" for n in exp["outputs"]]
    lines += ["row " + " ".join(row) for row in exp["table"]]
    path.write_text("\n".join(lines) + "\n")
    return path


@functools.lru_cache(maxsize=None)
def reference(model: str, fmi: int, steps: int = STEPS, clock: str = "multiples",
              driven: bool = True) -> tuple[tuple[float, ...], ...]:
    """fmpy's run of the experiment in this process, the reference every importer is held to;
    with another `clock`, fmpy stepping as that importer does."""
    built = standalone(model, fmi)
    return tuple(tuple(r) for r in fmpy_run.run(str(built.path), experiment(built, steps, clock, driven)))


def rows_of(text: str) -> list[list[float]]:
    """The rows a C driver printed (hex floats, one step a line; other lines ignored)."""
    return [[float.fromhex(x) for x in line.split()[1:]] for line in text.splitlines() if line.startswith("row ")]


def largest_difference(a, b) -> float:
    assert len(a) == len(b) and all(len(x) == len(y) for x, y in zip(a, b)), (len(a), len(b))
    return max(abs(x - y) for r, s in zip(a, b) for x, y in zip(r, s))


def compile_c(sources: list[Path], out: Path, *flags: str, libraries: tuple[str, ...] = (),
              compiler: str = "cc") -> Path:
    """An executable of `sources` (tests/native and FMU sources), with the FMI headers fmpy ships,
    linked with `libraries` (linker arguments, after the sources)."""
    command = [compiler, "-std=c11", "-O1", "-g", "-Wall", "-ffp-contract=off", f"-I{NATIVE}", f"-I{fmi_headers()}",
               *flags, *map(str, sources), "-o", str(out), *libraries, "-lm", "-ldl", "-lpthread"]
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(command)}\n{done.stderr[-4000:]}"
    return out


def run(command: list, timeout: float = 600, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in command], capture_output=True, text=True, timeout=timeout, **kwargs)


def json_rows(text: str) -> dict:
    data = json.loads(text.strip().splitlines()[-1])
    data["rows"] = [[float.fromhex(x) for x in r] for r in data["rows"]]
    return data

"""The repository's C importer (``tests/native/fmu_importer.c``) from Python, for the tests and
``make bench``: compiled for a platform (this machine's with ``cc``, Windows x86-64 and Linux
arm64 with Zig's ``cc``), run natively or under an emulator (``wine64``, ``qemu-aarch64``) on an
unpacked FMU, its printed rows read back; and the same run in fmpy, the oracle on this machine.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from armrobot.fmu import platforms as P
from armrobot.fmu.archive import fmi_headers

SOURCE = Path(__file__).resolve().parent / "native" / "fmu_importer.c"
WINE = Path("/usr/lib/wine/wine64")
QEMU = "qemu-aarch64"
ARM64_ROOT = Path("/usr/aarch64-linux-gnu")  # Debian's libc6-arm64-cross: the loader and libc for qemu -L
# what each emulated platform needs from Debian, and the file that shows it is there
DEBIAN = {"x86_64-windows": (["wine64"], WINE),
          "aarch64-linux": (["qemu-user", "libc6-arm64-cross"], ARM64_ROOT / "lib" / "ld-linux-aarch64.so.1")}


def debian_packages(platform: str) -> str | None:
    """Install what running `platform`'s binaries here needs (apt-get, as root), unless present;
    None when ready, else why not (the reason to skip)."""
    packages, probe = DEBIAN[platform]
    ready = lambda: probe.exists() and (platform != "aarch64-linux" or shutil.which(QEMU))  # noqa: E731
    if ready():
        return None
    if not shutil.which("apt-get") or os.geteuid() != 0:
        return f"{', '.join(packages)} missing and cannot be installed here (no apt-get, or not root)"
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    install = ["apt-get", "install", "-y", "--no-install-recommends", *packages]
    done = subprocess.run(install, capture_output=True, text=True, env=env)
    if done.returncode != 0:  # a stale or missing package list: update once, then again
        subprocess.run(["apt-get", "update"], capture_output=True, env=env)
        done = subprocess.run(install, capture_output=True, text=True, env=env)
    if done.returncode != 0 or not ready():
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        return f"apt-get install {' '.join(packages)} failed: {last}"
    return None


def build_importer(platform: str, folder: Path) -> Path:
    """The importer compiled for `platform` (a name of armrobot.fmu.platforms: this machine's
    with cc, the others with Zig) into `folder`."""
    p = P.PLATFORMS[platform]
    exe = folder / f"fmu_importer-{platform}{'.exe' if p.suffix == '.dll' else ''}"
    if p.name == P.HOST:
        command = ["cc", "-D_DEFAULT_SOURCE"]
    else:
        command = [sys.executable, "-m", "ziglang", "cc", "-target", p.zig] + (
            [] if p.suffix == ".dll" else ["-D_DEFAULT_SOURCE"])
    libraries = [] if p.suffix == ".dll" else ["-ldl", "-lm", "-lpthread"]
    subprocess.run(command + ["-std=c11", "-O2", "-Wall", f"-I{fmi_headers()}", "-o", str(exe),
                              str(SOURCE), *libraries], check=True, cwd=folder)
    return exe


@dataclass
class Plan:
    """What a run does: parameters (name -> value), inputs (name -> (wave, amplitude, period),
    wave sin, cos or tri), the outputs read (None: every output), STEPS steps of H s, the
    FMU-state check after step `state_at` (0: none) and the reset check; or, for timing only,
    `time_runs` timed runs of the steps or `lifecycle_runs` of instantiate to free."""

    parameters: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)
    outputs: list | None = None
    steps: int = 200
    h: float = 1e-3
    state_at: int = 0
    reset: bool = False
    time_runs: int = 0
    lifecycle_runs: int = 0


@dataclass
class Unpacked:
    """An FMU unpacked into `folder`: its model description (fmpy's reading of it) and FMI version."""

    path: Path
    folder: Path

    def __post_init__(self):
        from fmpy import read_model_description

        self.md = read_model_description(str(self.path))
        self.fmi = int(self.md.fmiVersion[0])
        self.variables = {v.name: v for v in self.md.modelVariables}
        with zipfile.ZipFile(self.path) as z:
            z.extractall(self.folder)

    @property
    def token(self) -> str:
        return self.md.guid  # fmpy reads FMI 3.0's instantiationToken into guid too

    @property
    def identifier(self) -> str:
        return self.md.coSimulation.modelIdentifier

    def binary(self, platform: str = P.HOST) -> Path:
        p = P.PLATFORMS[platform]
        return self.folder / "binaries" / P.folder(p, self.fmi) / f"{self.identifier}{p.suffix}"

    def outputs(self) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == "output"]


def _windows_path(path: Path) -> str:
    """`path` as a Windows program under wine sees it: drive Z: is the root of this machine."""
    return "Z:" + str(path).replace("/", "\\")


def importer_command(exe: Path, platform: str, fmu: Unpacked, plan: Plan) -> list[str]:
    """The command line that runs `plan` on `fmu`'s `platform` binary with the importer `exe`
    (built for that platform), under its emulator if any."""
    windows = P.PLATFORMS[platform].suffix == ".dll"
    resources = fmu.folder / "resources"
    if fmu.fmi == 2:  # a file URI; on Windows file:///Z:/...
        location = f"file:///Z:{resources.as_posix()}" if windows else resources.as_uri()
    else:  # a native path with its trailing separator
        location = _windows_path(resources) + "\\" if windows else f"{resources}/"
    binary = _windows_path(fmu.binary(platform)) if windows else str(fmu.binary(platform))
    args = [str(fmu.fmi), binary, location, fmu.token, str(plan.steps), repr(plan.h)]
    for name, value in plan.parameters.items():
        v = fmu.variables[name]
        kind = {"Boolean": "--bool", "String": "--string"}.get(v.type, "--real")
        text = str(int(bool(value))) if kind == "--bool" else (value if kind == "--string" else repr(float(value)))
        args += [kind, f"{v.valueReference}={text}"]
    for name, (wave, amplitude, period) in plan.inputs.items():
        args += ["--input", f"{fmu.variables[name].valueReference}={wave}:{amplitude!r}:{period!r}"]
    outputs = fmu.outputs() if plan.outputs is None else plan.outputs
    args += ["--outputs", ",".join(str(fmu.variables[n].valueReference) for n in outputs)]
    if plan.state_at:
        args += ["--state-at", str(plan.state_at)]
    if plan.reset:
        args.append("--reset")
    if plan.time_runs:
        args += ["--time", str(plan.time_runs)]
    if plan.lifecycle_runs:
        args += ["--lifecycle", str(plan.lifecycle_runs)]
    if windows:
        return [str(WINE), str(exe), *args]
    if platform == "aarch64-linux":
        return [QEMU, "-L", str(ARM64_ROOT), str(exe), *args]
    return [str(exe), *args]


def emulator_env() -> dict:
    """The environment of a run under wine or qemu: this one, wine's debug output off."""
    return dict(os.environ, WINEDEBUG="-all")


@dataclass
class Result:
    """What the importer printed: rows (time, inputs, outputs) after initialisation and each
    step, string parameters read back, passed checks, the Python libraries it had mapped, and
    with timing (kind "steps" or "lifecycle") each run's wall-clock and CPU seconds."""

    rows: np.ndarray
    strings: dict
    checks: dict
    python_modules: list
    times: dict
    stdout: str


def parse(stdout: str) -> Result:
    rows, strings, checks, found, modules, times = [], {}, {}, [], None, {}
    for line in stdout.splitlines():
        word, _, rest = line.partition(" ")
        if word == "row":
            rows.append([float(x) for x in rest.split()[1:]])
        elif word == "string":
            vr, _, text = rest.partition(" ")
            strings[int(vr)] = text
        elif word == "check":
            name, status, count = rest.split()
            checks[name] = (status, int(count))
        elif word == "python-module":
            found.append(rest)
        elif word == "python-modules":
            modules = found if rest.isdigit() and int(rest) == len(found) else found + [f"unknown: {rest}"]
        elif word.startswith("time-"):
            _, wall, cpu = rest.split()
            times.setdefault(word[5:], []).append((float(wall), float(cpu)))
    return Result(np.array(rows), strings, checks, modules, times, stdout)


def run(exe: Path, platform: str, fmu: Unpacked, plan: Plan, env: dict | None = None, timeout: float = 300) -> Result:
    """Run `plan` in the importer; fails with its stderr if it exits with an error."""
    done = subprocess.run(importer_command(exe, platform, fmu, plan), capture_output=True, text=True, env=env,
                          timeout=timeout, cwd=fmu.folder)
    assert done.returncode == 0, f"importer exit {done.returncode}: {done.stderr[-3000:]}"
    return parse(done.stdout)


def fmpy_rows(fmu: Unpacked, plan: Plan, inputs: np.ndarray) -> np.ndarray:
    """The importer's rows as fmpy gives them for the same FMU (this machine's binary), parameters
    and plan, the inputs of each step those of `inputs` (the importer's rows, so that both apply
    the same bits whatever the platform's sin)."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    cls = FMU2Slave if fmu.fmi == 2 else FMU3Slave
    f = cls(guid=fmu.token, unzipDirectory=str(fmu.folder), modelIdentifier=fmu.identifier, instanceName="fmpy")
    f.instantiate()
    real = f.setReal if fmu.fmi == 2 else f.setFloat64
    get = f.getReal if fmu.fmi == 2 else f.getFloat64
    for name, value in plan.parameters.items():
        v = fmu.variables[name]
        if v.type == "Boolean":
            f.setBoolean([v.valueReference], [bool(value)])
        elif v.type == "String":
            f.setString([v.valueReference], [value])
        else:
            real([v.valueReference], [float(value)])
    if fmu.fmi == 2:
        f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    ins = [fmu.variables[n].valueReference for n in plan.inputs]
    outs = [fmu.variables[n].valueReference for n in (fmu.outputs() if plan.outputs is None else plan.outputs)]
    rows = [[0.0, *get(ins), *get(outs)]]
    for k in range(plan.steps):
        u = [float(x) for x in inputs[k + 1, 1:1 + len(ins)]]
        real(ins, u)
        f.doStep(k * plan.h, plan.h)
        rows.append([(k + 1) * plan.h, *u, *get(outs)])
    f.terminate()
    f.freeInstance()
    return np.array(rows)

"""Building co-simulation FMUs of a bundled robot (with or without the arm).

The FMU holds the slave (pythonfmu for FMI 2.0, pythonfmu3 for FMI 3.0), the audited
model description, how it was built, and armrobot's runtime code, so that it runs on
any machine with a Python that has armrobot's third-party runtime dependencies
(exudyn, numpy, scipy, jsonschema) — without armrobot's source tree.

``--arm``: ``none`` (robot alone), ``passive`` (the subject's arm, relaxed: passive joint
moments on, no arm inputs), ``active`` (the arm with torque inputs on elv_angle and
elbow_flexion, no passive moments).
"""

from __future__ import annotations

import json
import re
import shutil
import sys
import tempfile
import uuid
from pathlib import Path

import armrobot
from armrobot.errors import ArmrobotError, refuse_overwrite
from armrobot.models import library
from armrobot.models.description import read_json_object
from armrobot.models.robots.params import bundled
from armrobot.plant.audit import audit

from .unit import BUILD_FILE, DESCRIPTION_FILE

ARM_OPTIONS = ("none", "passive", "active")
HERE = Path(__file__).resolve().parent
RUNTIME_PACKAGES = ("models", "plant", "data", "controllers", "fmu")


def _renamed(code: str, package: str) -> str:
    """`code` importing `package` wherever it imports armrobot."""
    code = re.sub(r"^(\s*)import armrobot$", rf"\1import {package} as armrobot", code, flags=re.M)
    code = re.sub(r"\b(from|import) armrobot(?=[.\s])", rf"\1 {package}", code)
    return code.replace('resources.files("armrobot.', f'resources.files("{package}.')


def _copy_runtime(dest: Path, package: str) -> None:
    """armrobot's code, as installed, under dest/`package`, a package name of this build's own:
    FMUs of other builds in the same process keep their own code (and their own folders)."""
    import importlib

    root = Path(armrobot.__file__).resolve().parent
    target = dest / package
    target.mkdir(parents=True)
    for f in ("__init__.py", "errors.py"):
        shutil.copy2(root / f, target / f)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "bundled", "*.c3d")
    for name in RUNTIME_PACKAGES:
        source = Path(importlib.import_module(f"armrobot.{name}").__file__).resolve().parent
        shutil.copytree(source, target / name, ignore=ignore)
    for f in target.rglob("*.py"):
        f.write_text(_renamed(f.read_text(), package))


def build_fmu(robot: str, out: str | Path, side: str = "right", arm: str = "none", fmi: int = 2,
              parameters: str | Path | dict | None = None, force: bool = False) -> Path:
    """Build an FMU of `robot` (a bundled robot name) at `out` (.fmu); returns its path."""
    out = Path(out)
    if out.suffix != ".fmu":
        raise ArmrobotError(f"{out}: an FMU file name must end with .fmu")
    refuse_overwrite(out, force)
    if robot not in library.ROBOTS:
        raise ArmrobotError(f"build-fmu: unknown robot {robot!r}; bundled robots: {', '.join(library.ROBOTS)}")
    if arm not in ARM_OPTIONS:
        raise ArmrobotError(f"build-fmu: --arm must be one of {', '.join(ARM_OPTIONS)}")
    if fmi not in (2, 3):
        raise ArmrobotError("build-fmu: --fmi must be 2 or 3")
    name = robot + (library.COUPLED if arm != "none" else "")
    params = parameters if parameters is None or isinstance(parameters, dict) else read_json_object(parameters)
    desc = library.model(name, side, params, passive_moments=arm == "passive")
    result = audit(desc)
    if not result.consistent:
        problems = "; ".join(result.violations) or result.assembly_error or (
            f"declared {desc.intended_dof}, Grübler {result.grubler.dof}, numerical {result.numerical_dof}")
        raise ArmrobotError(f"build-fmu: {desc.label} fails its DOF audit, FMU refused: {problems}")
    # the robot's own (unfitted) parameters go along, so that a rebuild for another side
    # or subject at instantiation reads no package file
    module = library.ROBOTS[robot]
    base = params if params is not None else {k: v for k, v in bundled(module.DEFAULT_PARAMETERS).items()
                                              if not k.startswith("_")}
    build = {"robot": robot, "side": side, "arm": arm, "fmi": fmi, "parameters": base,
             "fit_to_subject": params is None, "armrobot_version": armrobot.__version__}
    with tempfile.TemporaryDirectory(prefix="armrobot_fmu_") as tmp:
        stage = Path(tmp)
        (stage / BUILD_FILE).write_text(json.dumps(build, indent=1))
        (stage / DESCRIPTION_FILE).write_text(json.dumps(desc.to_dict(), indent=1))
        tag = uuid.uuid4().hex[:12]
        package = f"armrobot_{tag}"
        script = stage / "src"
        script.mkdir()
        _copy_runtime(script / "armrobot_runtime", package)  # beside the slave: pythonfmu imports it from there
        # module and package names of its own, so that FMUs of different builds can share a process
        slave = script / f"armrobot_plant_{tag}.py"
        slave.write_text(_renamed((HERE / ("slave_fmi2.py" if fmi == 2 else "slave_fmi3.py")).read_text(), package))
        files = [stage / BUILD_FILE, stage / DESCRIPTION_FILE, script / "armrobot_runtime"]
        built = stage / "dist"
        if fmi == 2:
            from pythonfmu.builder import FmuBuilder

            path = FmuBuilder.build_FMU(slave, built, project_files=files, canGetAndSetFMUstate=True,
                                        canSerializeFMUstate=True)
        else:
            from pythonfmu3.builder import FmuBuilder

            path = FmuBuilder.build_FMU(slave, built, project_files=files, canGetAndSetFMUState=True,
                                        canSerializeFMUState=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(path), str(out))
        _forget(package, slave.stem, stage)
    return out


def _forget(package: str, module: str, stage: Path) -> None:
    """Drop what building imported from the staging folder, which is about to vanish, so that
    an FMU built and then run in the same process imports its own unpacked copy."""
    for name in list(sys.modules):
        if name in (package, module) or name.startswith(package + "."):
            del sys.modules[name]
    sys.path[:] = [p for p in sys.path if not p.startswith(str(stage))]

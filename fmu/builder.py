"""Building co-simulation FMUs of a bundled robot (with or without the arm).

The FMU holds armrobot's FMI binary (``fmu/native``, built when armrobot is installed),
the audited model description, how it was built, and armrobot's runtime code, so that
it runs on any machine with a Python that has armrobot's third-party runtime
dependencies (exudyn, numpy, scipy, jsonschema) — without armrobot's source tree.
The binary calls :mod:`armrobot.fmu.slave` in the importer's own Python (or in the
building Python's libpython when the importer has none).

``--arm``: ``none`` (robot alone), ``passive`` (the subject's arm, relaxed: passive joint
moments on, no arm inputs), ``active`` (the arm with torque inputs on elv_angle and
elbow_flexion, no passive moments).
"""

from __future__ import annotations

import importlib
import importlib.machinery
import json
import platform
import re
import sys
import sysconfig
import uuid
import zipfile
from pathlib import Path

import armrobot
from armrobot.errors import ArmrobotError, atomic_write, refuse_overwrite
from armrobot.models import library
from armrobot.models.arms.anthropometry import Subject
from armrobot.plant.audit import audit
from armrobot.plant.reduced_plant import select
from armrobot.plant.system import Plant

from .modeldescription import model_description
from .unit import BUILD_FILE, DESCRIPTION_FILE, REDUCED_FILE, check_runnable, description_digest

ARM_OPTIONS = ("none", "passive", "active")
HERE = Path(__file__).resolve().parent
CONFIG_FILE = "armrobot_fmu.txt"  # read by the binary (fmu/native/bridge.c): module=, libpython=, home=
RUNTIME_PACKAGES = ("models", "plant", "data", "controllers", "fmu")
# armrobot's own top-level modules the runtime does not take: the layers above it (every other
# one goes along, e.g. errors.py and names.py, which the runtime packages import)
NOT_RUNTIME = ("cli.py", "api.py")


def _renamed(code: str, package: str) -> str:
    """`code` importing `package` wherever it imports armrobot."""
    code = re.sub(r"^(\s*)import armrobot$", rf"\1import {package} as armrobot", code, flags=re.M)
    code = re.sub(r"\b(from|import) armrobot(?=[.\s])", rf"\1 {package}", code)
    return code.replace('resources.files("armrobot.', f'resources.files("{package}.')


def _runtime(package: str):
    """(path, text) of armrobot's runtime modules and data as installed, renamed to `package`,
    a package name of this build's own: FMUs of other builds in the same process keep their
    own code (and their own folders)."""
    root = Path(armrobot.__file__).resolve().parent
    for f in sorted(root.glob("*.py")):
        if f.name not in NOT_RUNTIME:
            yield f.name, _renamed(f.read_text(), package)
    for name in RUNTIME_PACKAGES:
        source = Path(importlib.import_module(f"armrobot.{name}").__file__).resolve().parent
        for f in sorted(source.rglob("*")):
            relative = f.relative_to(source)
            if f.is_dir() or "__pycache__" in relative.parts or "bundled" in relative.parts or f.suffix not in (
                    ".py", ".json"):
                continue
            text = f.read_text()
            yield f"{name}/{relative.as_posix()}", _renamed(text, package) if f.suffix == ".py" else text


def _arm_of(desc) -> str:
    """The --arm a description file stands for: none (no arm), passive (with the arm's passive
    joint moments) or active (without: the arm is driven by its torque inputs)."""
    if not any(c.name.startswith("arm.") for c in desc.coordinates):
        return "none"
    return "passive" if desc.passive_moments else "active"


def build_arm(model: str, arm: str | None) -> str | None:
    """The arm an FMU of `model` gets with `arm` (None: the model's default): ``none``, ``passive``
    or ``active``; a bundled ``ROBOT+arm`` defaults to passive, a robot to none; None for a
    description file (its own arm decides)."""
    if Path(model).suffix == ".json":
        return None
    return arm or ("passive" if model.endswith(library.COUPLED) else "none")


ARM_MEANING = {"none": "the robot alone", "passive": "passive joint moments", "active": "arm torque inputs"}


def arm_line(model: str, arm: str | None, fmu: str | Path) -> str:
    """What the FMU built of `model` with `arm` (None: the model's default) holds as its arm, in
    words, e.g. ``passive (passive joint moments), the model's default``."""
    built = _build_record(fmu)["arm"]
    why = "as given" if arm else ("as the description file" if build_arm(model, None) is None else
                                  "the model's default")
    return f"{built} ({ARM_MEANING[built]}), {why}"


def _model_for(model: str, side: str, arm: str | None, parameters, subject: Subject | None):
    """(description, arm, robot, full robot parameters, whether they are fitted to the subject) for a
    bundled robot, (description, arm, None, None, False) for a description file."""
    if Path(model).suffix == ".json":
        if subject is not None:
            raise ArmrobotError(f"build-fmu: {model} is a description file: its arm, if any, is built for the subject "
                                "it records; a subject cannot be given")
        desc = library.model(model, side, parameters)
        found = _arm_of(desc)
        if arm not in (None, found):
            raise ArmrobotError(f"build-fmu: {model} describes a model with arm: {found}, not --arm {arm}")
        return desc, found, None, None, False
    robot = model[: -len(library.COUPLED)] if model.endswith(library.COUPLED) else model
    if robot not in library.ROBOTS:
        raise ArmrobotError(f"build-fmu: unknown model {model!r}; bundled robots: {', '.join(library.ROBOTS)} "
                            f"(with --arm passive|active for the arm), or a description .json")
    if model.endswith(library.COUPLED) and arm == "none":
        raise ArmrobotError(f"build-fmu: {model} is the robot with the arm; --arm none contradicts it "
                            f"(use --model {robot} --arm none, or --arm passive|active)")
    arm = build_arm(model, arm)
    if subject is not None and arm == "none":
        raise ArmrobotError(f"build-fmu: a subject is for the arm, and {model} with arm none is the robot alone "
                            f"(use --model {robot}{library.COUPLED} or --arm passive|active)")
    if arm not in ARM_OPTIONS:
        raise ArmrobotError(f"build-fmu: --arm must be one of {', '.join(ARM_OPTIONS)}")
    name = robot + (library.COUPLED if arm != "none" else "")
    # read once; the complete set gives the model and the fit `parameters` give
    base, fit = library.robot_parameters(robot, parameters)
    desc = library.model(name, side, base, subject, passive_moments=arm == "passive")
    # the robot's own (unfitted, complete) parameters go along, so that a rebuild for another
    # side or subject at instantiation reads no package file
    return desc, arm, robot, dict(base), fit


def build_fmu(model: str, out: str | Path, side: str = "right", arm: str | None = None, fmi: int = 2,
              parameters: str | Path | dict | None = None, force: bool = False,
              subject: Subject | None = None, plant: str | None = None) -> Path:
    """Build an FMU at `out` (.fmu) of `model`; returns its path.

    `model` is a bundled robot (``kinarm-exo``, ``kinarm-exo-4link``; ``ROBOT+arm`` means
    ``--arm passive``) or a description ``.json`` (its arm, if any, decides `arm`).
    `arm`: ``none`` (default for a robot), ``passive`` or ``active``; `parameters` a full
    or partial robot parameter set (file or dict); `subject` the arm's subject (default:
    the study's). `plant`: ``reduced`` (the exact reduced plant, RK4; refused when its check
    fails), ``full`` (the stepping plant) or None: reduced wherever the check passes
    (:func:`plant_inside` says which plant an FMU holds, and why). The file is written whole
    or not at all, with the user's umask.
    """
    out = Path(out)
    if out.suffix != ".fmu":
        raise ArmrobotError(f"{out}: an FMU file name must end with .fmu")
    refuse_overwrite(out, force)
    if fmi not in (2, 3):
        raise ArmrobotError("build-fmu: --fmi must be 2 or 3")
    desc, arm, robot, base, fit = _model_for(model, side, arm, parameters, subject)
    result = audit(desc)
    if not result.consistent:
        problems = "; ".join(result.violations) or result.assembly_error or (
            f"declared {desc.intended_dof}, Grübler {result.grubler.dof}, numerical {result.numerical_dof}")
        raise ArmrobotError(f"build-fmu: {desc.label} fails its DOF audit, FMU refused: {problems}")
    plant_of_desc = Plant(desc)
    _check_runnable(plant_of_desc, arm, model)
    reduced, plant_check = select(plant_of_desc, plant)
    subject_info = _subject_record(desc, arm, robot, subject)
    token = uuid.uuid4()
    tag = token.hex[:12]
    description_text = json.dumps(desc.to_dict(), indent=1)
    build = {"robot": robot if robot is not None else str(model), "side": side, "arm": arm, "fmi": fmi,
             "parameters": base,
             "fit_to_subject": fit,
             "subject": subject_info,
             "armrobot_version": armrobot.__version__, "token": "{" + str(token) + "}", "model_name": desc.name,
             "python": _python(), "plant": "full" if reduced is None else "reduced", "plant_check": plant_check,
             # the embedded description was validated here: an unchanged copy skips the schema check at start
             "description_sha256": description_digest(description_text)}
    identifier = _model_identifier(out)
    with atomic_write(out) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as fmu:
        fmu.writestr("modelDescription.xml", model_description(build, identifier))
        fmu.write(_binary(fmi), f"{_platform_folder(fmi)}/{identifier}.so")
        package = f"armrobot_{tag}"
        fmu.writestr(f"resources/{CONFIG_FILE}", (f"module={package}.fmu.slave\n"
                                                  f"libpython={_libpython()}\nhome={sys.base_prefix}\n"))
        fmu.writestr(f"resources/{BUILD_FILE}", json.dumps(build, indent=1))
        fmu.writestr(f"resources/{DESCRIPTION_FILE}", description_text)
        if reduced is not None:
            fmu.writestr(f"resources/{REDUCED_FILE}", reduced.equations.dumps())
        for name, code in _runtime(package):
            fmu.writestr(f"resources/{package}/{name}", code)
    return out


def _subject_record(desc, arm: str, robot: str | None, subject: Subject | None) -> dict | None:
    """The build file's record of the subject the arm is built for (None without an arm): sex,
    stature (m), mass (kg) and measured lengths (m). The subject as given (measured lengths apart
    from scaled ones), so that a rebuild for another side or stature keeps its sex and
    measurements; for a description file (`robot` None) the subject its arm records."""
    if arm == "none":
        return None
    if robot is None:
        built = desc.metadata.get("arm", {}).get("subject", {})
        return {k: built.get(k) for k in ("sex", "height", "mass")} | {"measured": built.get("lengths", {})}
    given = subject or Subject()
    return {"sex": given.sex, "height": given.height, "mass": given.mass, "measured": dict(given.lengths)}


def _check_runnable(plant: Plant, arm: str, model: str) -> None:
    """Refuse a model whose FMU would build but stop at initialisation, with the reason."""
    try:
        check_runnable(plant, arm)
    except ArmrobotError as err:
        hint = ""
        if not plant.description.outputs and plant.description.metadata.get("imported_from"):
            hint = (" (an import-osim description without --model has no outputs: import it with --model, the "
                    "bundled model the file was exported from, e.g. --model kinarm-exo+arm)")
        raise ArmrobotError(f"build-fmu: {model}: FMU refused, it could not initialise: {err}{hint}") from None


def plant_inside(fmu: str | Path) -> str:
    """The line an FMU's build recorded about the plant inside it: reduced or full, and why."""
    return _build_record(fmu).get("plant_check", "plant: full")


def _build_record(fmu: str | Path) -> dict:
    """How an FMU was built (its resources' build file)."""
    with zipfile.ZipFile(fmu) as z:
        return json.loads(z.read(f"resources/{BUILD_FILE}"))


def _model_identifier(out: Path) -> str:
    """The FMU file's stem as a C identifier (the binary's name)."""
    name = re.sub(r"\W", "_", out.stem)
    return name if re.match(r"[A-Za-z_]", name) else f"armrobot_{name}"


def _platform_folder(fmi: int) -> str:
    """The binaries/ folder of this platform (the binary is built for Linux on x86-64 only)."""
    if sys.platform != "linux" or platform.machine() != "x86_64":
        raise ArmrobotError(f"build-fmu: FMUs are built on Linux x86-64 only, not {sys.platform} {platform.machine()}")
    return "binaries/linux64" if fmi == 2 else "binaries/x86_64-linux"


def _binary(fmi: int) -> Path:
    """The FMI `fmi` binary built with armrobot (setup.py, fmu/native)."""
    found = [p for suffix in importlib.machinery.EXTENSION_SUFFIXES for p in HERE.glob(f"_fmi{fmi}_binary{suffix}")]
    if not found:
        raise ArmrobotError(f"build-fmu: the FMI {fmi} binary (_fmi{fmi}_binary) is missing from {HERE}; "
                            "reinstall armrobot (pip install .) with a C compiler present")
    return found[0]


def _libpython() -> str:
    """This Python's shared library, for importers with no Python of their own ('' if static)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    return str(Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY"))


def _python() -> dict:
    """The building Python, recorded so that an FMU can say what it was built with."""
    site = [p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()]
    return {"executable": sys.executable, "version": sys.version.split()[0], "site_packages": site}

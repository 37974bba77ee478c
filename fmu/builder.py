"""Building co-simulation FMUs of a bundled robot (with or without the arm) or a description file.

Two kinds of plant FMU, one interface (:mod:`armrobot.fmu.unit`):

- **standalone** (the default wherever the exact reduced plant's check passes): plain C, no
  Python at import. The binary (``fmu/native``: the FMI layer and the C unit in ``plant/``,
  over the reduced plant of ``plant/native``) reads only the model data generated here
  (``resources/armrobot_plant.bin``, :mod:`armrobot.fmu.standalone`). It is compiled for
  every FMI platform (:mod:`armrobot.fmu.platforms`) and carries its C sources;
- **Python-hosted** (``--plant full``, a description whose reduced check fails, or
  ``runtime="python"``): the binary (``fmu/native/python``) runs :mod:`armrobot.fmu.slave`
  in the importer's own Python, or in the building Python's libpython when the importer has
  none; the FMU holds armrobot's runtime code and needs a Python with exudyn, numpy, scipy
  and jsonschema on the importing machine. Linux x86-64 only.

``--arm``: ``none`` (robot alone), ``passive`` (the subject's arm, relaxed: passive joint
moments on, no arm inputs), ``active`` (the arm with torque inputs on elv_angle and
elbow_flexion, no passive moments).
"""

from __future__ import annotations

import importlib
import json
import re
import sys
import sysconfig
import uuid
import zipfile
from pathlib import Path

import armrobot
from armrobot.errors import ArmrobotError, refuse_overwrite
from armrobot.models import library
from armrobot.models.arms.anthropometry import Subject
from armrobot.plant.audit import audit
from armrobot.plant.reduced_plant import select
from armrobot.plant.system import Plant

from . import archive, platforms as P
from .modeldescription import model_description
from .standalone import MODEL_FILE, NotStandalone, height_range, model_data
from .unit import BUILD_FILE, DESCRIPTION_FILE, REDUCED_FILE, check_runnable, description_digest, value_references

ARM_OPTIONS = ("none", "passive", "active")
HERE = Path(__file__).resolve().parent
CONFIG_FILE = "armrobot_fmu.txt"  # read by the Python-hosted binary (fmu/native/python/bridge.c)
RUNTIMES = ("c", "python")  # the standalone C unit, or armrobot's Python in the importer
PYTHON_NEEDS = ("a Python 3.10+ with armrobot's runtime dependencies (exudyn, numpy, scipy, jsonschema) on the "
                "importing machine, Linux x86-64")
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
              subject: Subject | None = None, plant: str | None = None, platforms: str | list[str] = "all",
              runtime: str | None = None) -> Path:
    """Build an FMU at `out` (.fmu) of `model`; returns its path.

    `model` is a bundled robot (``kinarm-exo``, ``kinarm-exo-4link``; ``ROBOT+arm`` means
    ``--arm passive``) or a description ``.json`` (its arm, if any, decides `arm`).
    `arm`: ``none`` (default for a robot), ``passive`` or ``active``; `parameters` a full
    or partial robot parameter set (file or dict); `subject` the arm's subject (default:
    the study's). `plant`: ``reduced`` (the exact reduced plant, RK4; refused when its check
    fails), ``full`` (the stepping plant) or None: reduced wherever the check passes
    (:func:`plant_inside` says which plant an FMU holds, and why). `platforms`: ``all`` (every
    FMI platform: Linux, Windows and macOS, x86-64 and arm64 where the FMI version names
    them), ``host`` (this machine's only) or a list of names (:data:`armrobot.fmu.platforms.PLATFORMS`).
    `runtime`: ``c`` (standalone, the reduced plant only), ``python`` (Python-hosted) or None:
    standalone wherever it can be (:func:`runtime_of` says which an FMU is, and what its
    importer needs). The file is written whole or not at all, with the user's umask.
    """
    out = Path(out)
    if out.suffix != ".fmu":
        raise ArmrobotError(f"{out}: an FMU file name must end with .fmu")
    refuse_overwrite(out, force)
    if fmi not in (2, 3):
        raise ArmrobotError("build-fmu: --fmi must be 2 or 3")
    if runtime not in (None, *RUNTIMES):
        raise ArmrobotError(f"build-fmu: runtime must be one of {', '.join(RUNTIMES)}, not {runtime!r}")
    chosen = P.chosen(platforms, fmi)
    desc, arm, robot, base, fit = _model_for(model, side, arm, parameters, subject)
    result = audit(desc)
    if not result.consistent:
        problems = "; ".join(result.violations) or result.assembly_error or (
            f"declared {desc.intended_dof}, Grübler {result.grubler.dof}, numerical {result.numerical_dof}")
        raise ArmrobotError(f"build-fmu: {desc.label} fails its DOF audit, FMU refused: {problems}")
    plant_of_desc = Plant(desc)
    _check_runnable(plant_of_desc, arm, model)
    reduced, plant_check = select(plant_of_desc, plant)
    if runtime == "c" and reduced is None:
        raise ArmrobotError(f"build-fmu: a standalone FMU holds the reduced plant only ({plant_check})")
    token = uuid.uuid4()
    source_file = None if robot is not None else Path(model).name  # a file's name: no path of this machine
    description_text = json.dumps(desc.to_dict(), indent=1)
    build = {"robot": robot if robot is not None else source_file, "source_file": source_file, "side": side,
             "arm": arm, "fmi": fmi, "parameters": base,
             "fit_to_subject": fit,
             "subject": _subject_record(desc, arm, robot, subject),
             "armrobot_version": armrobot.__version__, "token": "{" + str(token) + "}", "model_name": desc.name,
             "plant": "full" if reduced is None else "reduced", "plant_check": plant_check,
             # the embedded description was validated here: an unchanged copy skips the schema check at start
             "description_sha256": description_digest(description_text)}
    if arm != "none" and robot is not None:
        build["subject_heights"] = height_range(build, desc.to_dict())
    identifier = archive.model_identifier(out)
    embedded = json.loads(description_text)
    entries: dict[str, bytes | str] = {}
    if reduced is not None and runtime != "python":
        try:
            entries[f"resources/{MODEL_FILE}"] = model_data(build, value_references(build), embedded,
                                                             reduced.equations.to_dict())
        except NotStandalone as err:
            if runtime == "c":
                raise ArmrobotError(f"build-fmu: no standalone FMU of {desc.label}: {err}") from None
            build["standalone_refused"] = str(err)
    if entries:
        build |= {"runtime": "c", "needs": "nothing: plain C, no Python",
                  "platforms": [p.name for p in chosen]}
        files = archive.FMI_LAYER + archive.STANDALONE + [archive.NATIVE / f"fmi{fmi}.c"]
        entries |= archive.binaries(files, fmi, identifier, chosen) | archive.sources(files, fmi, identifier)
    else:
        build |= {"runtime": "python", "needs": PYTHON_NEEDS, "platforms": [P.host()], "python": _python()}
        files = archive.FMI_LAYER + archive.PYTHON_HOSTED + [archive.NATIVE / f"fmi{fmi}.c"]
        entries |= archive.binaries(files, fmi, identifier, [P.PLATFORMS[P.host()]], ("dl", "pthread", "m"))
        package = f"armrobot_{token.hex[:12]}"
        entries[f"resources/{CONFIG_FILE}"] = (f"module={package}.fmu.slave\n"
                                              f"libpython={_libpython()}\nhome={sys.base_prefix}\n")
        for name, code in _runtime(package):
            entries[f"resources/{package}/{name}"] = code
    if reduced is not None:  # the equations checked here (the standalone binary has them in its model data)
        entries[f"resources/{REDUCED_FILE}"] = reduced.equations.dumps()
    sources = archive.source_files(files) if build["runtime"] == "c" else []
    entries["modelDescription.xml"] = model_description(build, identifier, sources)
    entries[f"resources/{BUILD_FILE}"] = json.dumps(build, indent=1)
    entries[f"resources/{DESCRIPTION_FILE}"] = description_text
    return archive.write(out, dict(sorted(entries.items(), key=lambda e: e[0] != "modelDescription.xml")))


def runtime_of(fmu: str | Path) -> str:
    """What an FMU's importer needs, in one line: nothing (standalone C, its platforms) or a Python."""
    build = _build_record(fmu)
    if build.get("runtime", "python") == "c":
        return f"standalone C (no Python needed), binaries for {', '.join(build['platforms'])}"
    why = f" ({build['standalone_refused']})" if build.get("standalone_refused") else ""
    return f"Python-hosted: its importer needs {build.get('needs', PYTHON_NEEDS)}{why}"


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


def _libpython() -> str:
    """This Python's shared library, for importers with no Python of their own ('' if static)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    return str(Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY"))


def _python() -> dict:
    """The building Python, recorded so that an FMU can say what it was built with."""
    site = [p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()]
    return {"executable": sys.executable, "version": sys.version.split()[0], "site_packages": site}

"""armrobot's Python API: what the command line does, as functions.

Everything here is also importable from :mod:`armrobot` itself (``armrobot.model``,
``armrobot.inverse`` …). SI units throughout, angles in rad. Robot angles and torques
are keyed by Kinarm's channel names: ``L1Ang``, ``L2Ang`` (global segment angles of the
upper arm and forearm, counter-clockwise seen from above, rad) and ``motor1``,
``motor2`` (motor torques conjugate to them, N·m); ``convention="study"`` reads and
writes the study's motor angles and torques (its Eq. 3–4) instead.

A typical session::

    import numpy as np
    import armrobot

    desc = armrobot.model("kinarm-exo+arm", subject=armrobot.Subject("female", 1.65, 60.0))
    plant = armrobot.Plant(desc)
    t = np.linspace(0.0, 1.0, 1001)
    angles = {"L1Ang": 0.2 * t, "L2Ang": np.pi / 2 + 0.3 * t}
    torques = armrobot.inverse(plant, t, angles)             # N·m, also the arm's torques
    motion = armrobot.forward(plant, t, {k: torques[k + "_torque"] for k in ("motor1", "motor2")},
                              start=({k: v[0] for k, v in angles.items()}, {"L1Ang": 0.2, "L2Ang": 0.3}))

Co-simulation: :func:`build_fmu` and :func:`build_controller_fmu` make FMUs,
:func:`system_of` wires FMUs and Python controllers by variable name into a
:class:`System`, :func:`cosimulate` steps it (fixed-step master over fmpy), and
:func:`write_ssp` / :func:`open_ssp` keep it as an SSP file (1.0 or 2.0);
:func:`cosimulate_ssp` runs an SSP file into a CSV file as the run goes
(docs/cosimulation.md lists the SSP and FMI features the master supports).

Reports: :func:`view` writes a model, a trial or a run's CSV as one self-contained HTML page
(the linkage and the arm in 3-D, the plots on the same time cursor; :mod:`armrobot.viewer`).

The command line (``armrobot …``) is a thin layer over these functions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from armrobot.controllers import Controller, PositionController, Reference
from armrobot.cosim.master import simulate as cosimulate
from armrobot.cosim.ssp import open_ssp, write_ssp
from armrobot.cosim.system import ComponentSpec, System
from armrobot.cosim.wiring import system_of, system_with
from armrobot.data.conventions import ANGLE_KEYS, TORQUE_KEYS, angles_from_kinarm, angles_to_kinarm, torques_from_kinarm, torques_to_kinarm
from armrobot.data.trial import Trial, check_sampling, checked_point, checked_series
from armrobot.errors import ArmrobotError, TrialError
from armrobot.fmu.builder import build_fmu
from armrobot.fmu.controllers import build_controller_fmu
from armrobot.models import library
from armrobot.models.arms.anthropometry import Subject
from armrobot.models.description import ModelDescription
from armrobot.plant import channels
from armrobot.plant.audit import DofAudit, audit
from armrobot.plant.control import closed_loop
from armrobot.plant.dynamics import check_mass, forward_dynamics
from armrobot.plant.motion import DEFAULT_CUTOFF_HZ
from armrobot.plant.reduced_plant import use
from armrobot.plant.replay import coupled_outputs, initial_state, motion_from_torques, motor_torques
from armrobot.plant.system import Plant

__all__ = ["model", "model_names", "Subject", "ModelDescription", "Plant", "audit", "DofAudit", "inverse", "forward",
           "verify", "Verification", "bundled_trials", "build_fmu", "Controller", "PositionController", "Reference",
           # co-simulation (armrobot.cosim): systems of FMUs and Python controllers wired by name, SSP files
           "build_controller_fmu", "system_of", "system_with", "System", "ComponentSpec", "cosimulate", "cosimulate_ssp",
           "write_ssp", "open_ssp",
           # the interactive 3-D replay report (armrobot.viewer)
           "view"]

Series = dict[str, np.ndarray]
Start = tuple[dict[str, float], dict[str, float]]


def model(name_or_path: str | Path, side: str = "right", subject: Subject | None = None,
          parameters: str | Path | dict | None = None, passive_moments: bool = False) -> ModelDescription:
    """A model description: a bundled model by name (see :func:`model_names`) or a description ``.json``.

    `side` ``"right"`` or ``"left"`` (the mirror image); `subject` the person whose arm a
    ``…+arm`` model carries (default: the study's subject, male, 1.82 m, 82 kg);
    `parameters` a robot parameter set (file or dict; all or some of the names that
    ``armrobot params`` lists: the others keep their bundled values); `passive_moments`
    adds the arm's passive joint moments. Raises :class:`armrobot.errors.ArmrobotError`
    subclasses with a one-line message on bad input.
    """
    return library.model("" if name_or_path is None else str(name_or_path), side, parameters, subject, passive_moments)


def model_names(robots_only: bool = False) -> list[str]:
    """Names of the bundled models (robots, the arm, each robot with the arm)."""
    return library.names(robots_only)


def _plant(target: ModelDescription | Plant) -> Plant:
    return target if isinstance(target, Plant) else Plant(target)


def inverse(target: ModelDescription | Plant, time: np.ndarray, angles: Series, rates: Series | None = None,
            accelerations: Series | None = None, cutoff_hz: float = DEFAULT_CUTOFF_HZ,
            convention: str = "kinarm", plant: str | None = None, progress=None) -> Series:
    """The torques that produce a recorded motion (mixed dynamics).

    `time` (s) and the robot's `angles` ``{"L1Ang", "L2Ang"}`` (rad) at those times;
    `rates` (rad/s) and `accelerations` (rad/s²) are used as given when both are there,
    else derived with a smoothing spline of half gain at `cutoff_hz` (Hz). Returns
    ``motor1_torque``, ``motor2_torque`` (N·m, in `convention`), the robot's joint torques
    ``shoulder_torque``, ``elbow_torque`` (Kinarm's TSHO = T1 − T2, TELB = T2) and, for a
    model with the arm, the arm's angles, speeds and joint torques and the hand–hand-rest
    force and moment (``interaction.…``, N and N·m). Inputs are checked as a trial's channels
    are (:func:`armrobot.data.trial.checked_series`): a TrialError names the argument, key and sample.
    `plant` ``reduced`` (the exact reduced plant, in closed form for all samples at once; refused
    when its check fails), ``full`` (the closed-chain Exudyn plant, sample by sample) or None:
    reduced wherever its check passes. `progress(done, total)` hears of the full plant's samples
    (e.g. :func:`armrobot.progress.meter`'s callback).
    """
    time = _checked_time("inverse", time)
    angles, rates, accelerations = (checked_series(f"inverse: {name}", time, series, ANGLE_KEYS,
                                                   angles=name == "angles")  # rates keyed by their angle
                                    for name, series in (("angles", angles), ("rates", rates),
                                                         ("accelerations", accelerations)))
    if rates is None or accelerations is None:  # derived by the smoothing spline: it needs the samples
        check_sampling("inverse: time", time, cutoff_hz)
    choice, plant = plant, _plant(target)
    use(plant, choice)
    convert = (lambda d: angles_to_kinarm(d, convention) if d else None)
    result, torques = motor_torques(plant, time, convert(angles), convert(rates), convert(accelerations), cutoff_hz,
                                    progress)
    recorded = torques_from_kinarm({k: torques[k] for k in ("motor1", "motor2")}, convention)
    out = {f"{name}_torque": value for name, value in recorded.items()}
    out.update({k: v for k, v in torques.items() if k.endswith("_torque")})
    if any(c.name.startswith("arm.") for c in plant.description.coordinates):
        out.update(coupled_outputs(plant, result))
    _check_finite("inverse", plant, result.motion.q, time, out)
    return out


def _check_finite(where: str, plant: Plant, q: np.ndarray, time: np.ndarray, results: Series) -> None:
    """Refuse a result that is not a number: the model's fault if it has no mass to move (naming its
    file), else one line naming the result and the first such sample."""
    for name, values in results.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            check_mass(plant, q[k])
            raise ArmrobotError(f"{plant.description.label}: {where}: {name} is not a finite number at sample {k} "
                                f"(t = {time[k]:g} s)")


def forward(target: ModelDescription | Plant, time: np.ndarray, torques: Series | None = None,
            start: Start | None = None, controllers: Sequence[Controller] = (), max_step: float = 1e-3,
            convention: str = "kinarm", plant: str | None = None, progress=None) -> Series:
    """The motion under motor torques and/or controllers (forward dynamics).

    `torques` ``{"motor1", "motor2"}`` (N·m, in `convention`, linear between the samples
    at `time`, s); `start` ``(angles, rates)`` at ``time[0]`` as ``{"L1Ang", "L2Ang"}`` dicts
    (rad, rad/s), default the neutral pose at rest; `controllers` follow the
    :class:`Controller` protocol (variables by name, e.g. ``robot.motor1.phi`` in,
    ``robot.motor1.tau`` out), are sampled every internal step of at most `max_step` (s)
    and add their torques to `torques`. Returns every angle output at `time`: ``L1Ang``,
    ``L2Ang`` (rad, in `convention`), ``shoulder_angle``, ``elbow_angle`` and, with the arm,
    the arm's angle outputs. `plant` ``reduced`` (the exact reduced plant; refused when its
    check fails), ``full`` (the closed-chain Exudyn plant) or None: reduced wherever its
    check passes. `progress(done, total)` hears of the steps taken one by one (the full plant's;
    the reduced plant's with controllers).
    """
    time = _checked_time("forward", time)
    torques = checked_series("forward: torques", time, torques, TORQUE_KEYS, required=convention != "kinarm")
    if start is not None:
        if len(start) != 2:
            raise TrialError("forward: start: expected (angles, rates), two dicts keyed L1Ang, L2Ang (rad, rad/s)")
        start = tuple(checked_point(f"forward: start {name}", dict(values), ANGLE_KEYS)
                      for name, values in zip(("angles", "rates"), start))
    choice, plant = plant, _plant(target)
    use(plant, choice)
    start_state = initial_state(plant) if start is None else initial_state(
        plant, angles_to_kinarm(dict(start[0]), convention), angles_to_kinarm(dict(start[1]), convention))
    kinarm = torques_to_kinarm(dict(torques), convention) if torques else {}
    try:
        if controllers:
            desc = plant.description
            pre = channels.robot_prefix(desc)
            loads = channels.loads_from_channel_torques(desc, {pre + k: v for k, v in kinarm.items()})
            motion = forward_dynamics(plant, time, loads, *start_state, max_step=max_step,
                                      controller=closed_loop(plant, _checked_controllers(plant, controllers)),
                                      progress=progress)
            values = {n: motion.q[:, i] for i, n in enumerate(plant.names)}
            angles = channels.angles(desc, values, [o.name for o in desc.outputs if o.kind == "angle"])
            outputs = {k[len(pre):] if pre and k.startswith(pre) else k: v for k, v in angles.items()}
        else:
            zero = np.zeros_like(time)
            _, outputs = motion_from_torques(plant, time, {k: kinarm.get(k, zero) for k in ("motor1", "motor2")},
                                             start_state, progress)
    except ArmrobotError:
        check_mass(plant, start_state[0])  # a model with no mass to move: the description's fault, said so
        raise
    outputs.update(angles_from_kinarm({k: outputs[k] for k in ("L1Ang", "L2Ang")}, convention))
    return outputs


def _checked_controllers(plant: Plant, controllers: Sequence[Controller]) -> list:
    """`controllers`, each of whose inputs is checked to be a variable of `plant` before the run
    (ArmrobotError naming the controller, the variable and close names)."""
    from armrobot.names import did_you_mean
    from armrobot.plant.control import variables

    known = variables(plant, plant.default_coordinates(), np.zeros(plant.n))
    for c in controllers:
        unknown = [n for n in getattr(c, "inputs", ()) if n not in known]
        if unknown:
            raise ArmrobotError(f"forward: controller {type(c).__name__}: input {unknown[0]!r} is not a variable of "
                                f"{plant.description.label}{did_you_mean(unknown[0], known)}")
    return list(controllers)


def _checked_time(where: str, time) -> np.ndarray:
    """`time` (s) as a float array: finite and strictly increasing, errors naming `where`'s argument."""
    return Trial(time, {}, source=f"{where}: time").time


def bundled_trials(condition: int | None = None) -> list[Path]:
    """The bundled SYNTHETIC trial files (.c3d; 4 conditions × 24), those of `condition` only if given."""
    from armrobot.verification.synthetic import bundled_dir

    return sorted(f for f in bundled_dir().glob("*.c3d") if condition is None or f.name.startswith(f"cond{condition}_"))


@dataclass
class Verification:
    """What :func:`verify` found: the evaluated trials, the failed ones, the summary (mean ± SD
    per condition, joint and metric, as ``summary.json`` holds it) and a note of what it chose."""

    trials: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    note: str = ""  # what the run chose for the user, e.g. the bundled synthetic set when no paths were given
    setup: str = ""  # the robot and plant it ran on, in one line (the report's subtitle)

    def write(self, out: str | Path, force: bool = False, report: bool = True) -> list[Path]:
        """Write ``trials.csv``, ``summary.json``, the figures and (with `report`) the interactive
        replay report ``report.html`` into folder `out`, as ``armrobot verify`` does: an earlier
        run's results there are kept unless `force`, and replaced together or not at all;
        returns the written paths (the two tables first, the report last)."""
        from armrobot.errors import make_folder
        from armrobot.verification import report as tables
        from armrobot.viewer import REPORT, report_of_verification

        out = Path(out)
        tables.check_earlier(out, force, lambda name: tables.verify_figure(name) or name == REPORT)
        make_folder(out)  # a file in its place: one OutputError line, as the commands' --out
        written = tables.write_results(out, self.trials, self.summary)[0]
        return written + ([report_of_verification(self.trials, out, self.setup)] if report else [])


def verify(paths: Iterable[str | Path] | None = None, model: str = "kinarm-exo", conditions: Sequence[int] = (1, 2, 3, 4),
           as_condition: int | None = None, side: str | None = None, jobs: int = 1, dask: str | None = None,
           plant: str | None = None, robot: str = "own", via_fmu: bool = False, progress=None,
           exclude: str | Path | None = None) -> Verification:
    """The study's verification and validation (its Tables 4 and 5) over trial files.

    `paths`: files or folders (.c3d, .csv, .mot, .sto); None (the default) is the bundled
    synthetic set, and ``note`` says so; an empty list (a glob that matched nothing) is refused;
    `model` the robot for files that carry no robot parameters; `conditions` those to
    run; `as_condition` the condition of files that do not say it; `side` the side of
    files that hold both. `jobs` local processes, or `dask` a Dask scheduler's address
    (``"local"``: a cluster started and closed here); the results do not depend on them.
    `plant` what the chains' forward steps integrate: ``reduced``, ``full`` or None (reduced
    wherever its check passes); `robot` ``own`` (each file's own 4-link parameters, else
    `model`) or a bundled robot for every file; `via_fmu` the forward steps through FMUs.
    A path that does not exist raises :class:`armrobot.errors.TrialError` before any trial runs;
    a bad file is returned in ``failed`` with its error, the others are evaluated. `progress`
    wraps the iterable of finished trials (e.g. a tqdm bar); `exclude`: a folder whose files are
    not trials (an earlier run's output inside the paths).
    """
    from armrobot.verification.report import setup_line
    from armrobot.verification.verification import evaluate_trials, summarise, trial_selection

    files, note = trial_selection(None if paths is None else [Path(p) for p in paths], exclude=exclude)
    good, failed = evaluate_trials(files, model, as_condition, tuple(conditions), side, robot, plant, via_fmu, jobs,
                                   dask, progress)
    return Verification(good, failed, summarise(good), note, setup_line(robot, model, plant, via_fmu))


def cosimulate_ssp(path: str | Path, out: str | Path, stop_time: float | None = None, step: float | None = None,
                   ordering: str = "gauss-seidel", record: list[str] | None = None, retry_smaller: bool = False,
                   strict: bool = False, allow_python: Sequence[str] = (), force: bool = False,
                   progress: bool = False, report: str | Path | None = None) -> tuple[int, float, float, int]:
    """Co-simulate the SSP file `path` and write the recorded columns to the CSV file `out` as
    the run goes (a block of rows at a time; the file appears, whole, when the run has ended;
    an existing one needs `force`). A run whose CSV cannot fit on the disk is refused before
    its first step. `allow_python`: modules whose Python components the file may use (none
    otherwise: a file alone never runs code); `strict`: warnings (e.g. an unconnected input)
    are errors; `report`: also write the run's replay report there (:func:`view`'s page, the
    plant drawn from the first armrobot plant FMU of the system). Returns the rows written, the
    first and last time (s) and the number of recorded variables."""
    from armrobot.cosim.recording import CsvRecording
    from armrobot.errors import refuse_overwrite

    out = Path(out)
    refuse_overwrite(out, force)  # before the run: a refused file costs no simulation
    if report is not None:
        refuse_overwrite(report, force)
    names: list[str] = []

    def recording(columns, kinds):
        names.extend(columns)
        return CsvRecording(out, columns, kinds, force)

    with open_ssp(path, allow_python) as system:
        rows, first, last = cosimulate(system, stop_time, step, ordering, record, retry_smaller, progress,
                                       strict=strict, recording=recording)
        plant = cosim_plant(system) if report is not None else None  # while the system's FMUs are unpacked
    if report is not None:
        from armrobot import viewer

        name, desc, side = plant or (None, None, None)
        viewer.report_of_cosim(out, desc, report, name, side, force)
    return rows, first, last, len(names)


def view(target: str | Path | ModelDescription, trial: str | Path | None = None, run: str | Path | None = None,
         out: str | Path = "view.html", force: bool = False, side: str = "right",
         cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> Path:
    """Write the interactive replay report of a model (a bundled name, a description ``.json`` or a
    :class:`ModelDescription`; `side` for a name or file) to `out` (.html; kept unless `force`): the
    linkage and the arm in 3-D and the plots on one time cursor (play / pause, slider, speed), in
    one HTML file that needs no server and no network (:mod:`armrobot.viewer`).

    Alone: the model at its neutral pose. With `trial` (.c3d, .csv, .mot, .sto): animated through
    the recording, with the model's inverse → forward round trip beside it (recorded against
    simulated joint angles and torques, the residuals; with the arm, the interaction force). With
    `run` (a CSV of ``forward``, ``inverse`` or ``cosim``): animated through the run, compared with
    `trial` when both are given. Returns `out`."""
    from armrobot import viewer

    desc = target if isinstance(target, ModelDescription) else model(target, side)
    return viewer.view(desc, trial, run, out, force, cutoff_hz)


def cosim_plant(system: System) -> tuple[str, ModelDescription, str | None] | None:
    """The plant of a co-simulated `system` for its report: (component name, the description its
    FMU embeds, the side its parameters set or None), of the first FMU component built by
    armrobot's build-fmu; None when it has none (the report then holds the plots alone)."""
    from armrobot.cosim.system import FMU
    from armrobot.errors import ArmrobotError
    from armrobot.viewer.runs import fmu_description

    for spec in system.components:
        if spec.kind == FMU:
            try:
                return spec.name, fmu_description(spec.source), spec.parameters.get("side")
            except ArmrobotError:
                continue
    return None

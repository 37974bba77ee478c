"""The study's verification and validation pipeline over trials (its §3.3–3.4, Tables 4–5).

Verification: the condition's simulation chain (:mod:`.conditions`) from the recorded
robot angles back to simulated robot angles; joint angles compared in degrees.
Validation (conditions 1, 2): the chain's mixed-dynamics robot torques against the
recorded applied torques CMD + FRC (as Kinarm's analysis software adds them), as
joint torques TSHO = T1 − T2, TELB = T2 in N·m. Metrics per trial and joint: RMSE,
%RMSE (RMSE / range of the recorded signal in the trial, in %), Pearson R.
"""

from __future__ import annotations

import json

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from armrobot.data.conventions import joint_angles, joint_torques
from armrobot.data.files import read_trial
from armrobot.data.trial import Trial, channel, check_sampling
from armrobot.errors import ArmrobotError, ArmrobotWarning, TrialError
from armrobot.plant.motion import DEFAULT_CUTOFF_HZ
from armrobot.models import library
from armrobot.models.arms.anthropometry import Subject, segment
from armrobot.models.robots import kinarm_exo_4link

if TYPE_CHECKING:  # the engine is imported where a trial runs: the report's process never loads Exudyn or scipy
    from armrobot.models.description import ModelDescription
    from armrobot.plant.system import Plant

JOINTS = ("shoulder", "elbow")
# The study's Tables 4 and 5 (means over its 24 trials per condition).
STUDY_VERIFICATION_RMSE_DEG = {1: (0.06, 0.06), 2: (0.05, 0.09), 3: (0.10, 0.27), 4: (0.05, 0.09)}
STUDY_VERIFICATION_R = {c: (1.00, 1.00) for c in (1, 2, 3, 4)}
STUDY_VALIDATION_RMSE_NM = {1: (0.07, 0.05), 2: (0.50, 0.30)}
STUDY_VALIDATION_R = {1: (0.99, 0.98), 2: (0.97, 0.92)}


def metrics(recorded: np.ndarray, simulated: np.ndarray) -> tuple[float, float, float]:
    """RMSE, %RMSE (of the recorded range) and Pearson R."""
    recorded, simulated = np.asarray(recorded, float), np.asarray(simulated, float)
    rmse = float(np.sqrt(np.mean((simulated - recorded) ** 2)))
    span = float(np.ptp(recorded))
    pct = 100.0 * rmse / span if span > 0 else float("nan")
    if np.std(recorded) == 0 or np.std(simulated) == 0:
        r = float("nan")
    else:
        r = float(np.corrcoef(recorded, simulated)[0, 1])
    return rmse, pct, r


@dataclass
class TrialResult:
    """Per-trial results: metric rows and the series the figures need."""

    file: str
    condition: int
    rows: list[dict] = field(default_factory=list)
    series: dict = field(default_factory=dict)
    error: str | None = None
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)  # accepted, but looks wrong (ArmrobotWarning), without the file
    view: object = None  # its run in the replay report, posed where its plant was (armrobot.viewer.page.RunData)


def _subject(trial: Trial, params: dict) -> Subject:
    """The subject of a trial whose robot is calibrated to it: upper arm = L1, forearm = L2 − hand."""
    base = Subject()
    hand = segment(base, "hand").length
    return Subject(base.sex, base.height, base.mass, (("upper_arm", params["L1"]), ("forearm", params["L2"] - hand)))


def check_robot(robot: str, field: str = "robot") -> None:
    """Refuse a `robot` choice (:func:`plants_for`) that is neither ``own`` nor a bundled robot,
    before any trial runs; `field` names it in the one line (e.g. ``--robot``)."""
    if robot != "own" and robot not in library.ROBOTS:
        raise ArmrobotError(f"{field} {robot!r}: expected own or a bundled robot ({', '.join(library.ROBOTS)})")


def trial_selection(paths: list | None, exclude: str | Path | None = None, where: str = "verify"
                    ) -> tuple[list[Path], str]:
    """The trial files of `paths` (files or folders; :func:`armrobot.data.files.trial_files`) and a
    note: None (no paths given at all) is the bundled synthetic set, and the note says so; an empty
    list (a glob that matched nothing) is refused, naming `where`."""
    from armrobot.data.files import trial_files
    from armrobot.verification.synthetic import bundled_dir

    if paths is None:
        files = trial_files([bundled_dir()], exclude=exclude)
        return files, (f"no trial paths given: the {len(files)} bundled SYNTHETIC trial file(s) in {bundled_dir()} "
                       "(made by armrobot, not recorded)")
    if not paths:
        raise TrialError(f"{where}: no trial paths given, only an empty list (a pattern that matched nothing?); give "
                         "trial files or folders, or none at all for the bundled synthetic set")
    return trial_files(paths, exclude=exclude), ""


def plants_for(trial: Trial, condition: int, model: str, robot: str = "own", variant=None) -> Plant:
    """The nominal plant a trial is simulated with; with the arm for conditions 2–4. `robot`
    ``own``: the file's own robot (4-link from its robot parameters) or, without them, the
    bundled `model`; a bundled robot name (``verify --robot kinarm-exo``): that robot.
    `variant` (a :class:`.sweep.Variant`) changes robot parameters, subject and friction."""
    from .sweep import Variant

    v = Variant.of(variant)
    params = trial.metadata.get("robot_parameters") if robot == "own" else None
    if robot != "own":
        model = robot
    if params:
        params = v.robot_parameters(params)

        def own() -> ModelDescription:
            _, elbow = joint_angles(trial.side_channel("L1Ang"), trial.side_channel("L2Ang"), trial.side)
            # the file's own robot: its dead centre is checked against the recorded motion, not an assumed range
            with kinarm_exo_4link.recorded_elbow(np.degrees(elbow.min()), np.degrees(elbow.max())):
                if condition == 1:
                    return library.model(kinarm_exo_4link.NAME, trial.side, params)
                return library.coupled(kinarm_exo_4link.NAME, trial.side, params, v.subject(_subject(trial, params)))

        try:
            text = None if kinarm_exo_4link.recording_matters(params) else json.dumps(params, sort_keys=True)
        except TypeError:  # not plain numbers: built for this trial alone
            text = None
        # the same parameters give the same description, whatever the recorded motion (text not None)
        desc = own() if text is None else _built(("own", condition == 1, trial.side, text, v.values), own)
    else:
        name = model if condition == 1 else model + library.COUPLED
        desc = _built((name, trial.side, v.values),
                      lambda: library.model(name, trial.side, v.robot_parameters(None), v.subject(None)))
    return plant_of(v.with_friction(desc))


_BUILT: dict[tuple, tuple] = {}  # key -> (description, the warnings its building gave), in this process
_BUILT_MAX = 16


def _built(key: tuple, build) -> ModelDescription:
    """The description `build()` gives, built once per process for `key` (all it depends on): every
    trial of a batch on the same model shares it (the 12-link coupled model takes ~20 ms to build and
    check), and hears of the warnings its building gave, as if it were built again."""
    if key not in _BUILT:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            desc = build()
        if len(_BUILT) >= _BUILT_MAX:
            _BUILT.pop(next(iter(_BUILT)))
        _BUILT[key] = desc, [(w.message, w.category) for w in caught]
    desc, said = _BUILT[key]
    for message, category in said:
        warnings.warn(message, category, stacklevel=2)
    return desc


_PLANTS: dict[str, Plant] = {}  # by description, in this process: a batch simulates every trial on a few models
_PLANTS_MAX = 8


def plant_of(desc) -> Plant:
    """The plant of `desc`, built once per process (its reduced plant, C plant and stepping plant
    with it): every trial of a batch with the same model shares it, as each runs to its end alone."""
    key = json.dumps([desc.label, desc.to_dict()], sort_keys=True)
    plant = _PLANTS.get(key)
    if plant is None:
        if len(_PLANTS) >= _PLANTS_MAX:
            _PLANTS.pop(next(iter(_PLANTS)))
        from armrobot.plant.system import Plant

        plant = _PLANTS[key] = Plant(desc)
    return plant


def evaluate(path: str | Path, model: str = "kinarm-exo", as_condition: int | None = None,
             conditions: tuple[int, ...] = (1, 2, 3, 4), side: str | None = None,
             forward=None, robot: str = "own", variant=None, plant: str | None = None, view: bool = False
             ) -> TrialResult | None:
    """Run one trial through its condition's chain; errors are returned, not raised, so
    that one bad file does not stop a batch. `forward(trial, plant, chain)`, when given,
    returns the robot angles that replace the chain's forward step (``verify --via-fmu``).
    `plant` ``reduced`` | ``full`` | None (reduced wherever its check passes): what the
    forward steps integrate (:func:`armrobot.plant.reduced_plant.use`). `view`: the result
    carries its run of the replay report (``view``), posed here on the trial's plant, so that
    the report's process builds no plant."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ArmrobotWarning)
            result = _evaluate(path, model, as_condition, conditions, side, forward, robot, variant, plant, view)
        if result is not None:
            result.warnings += [str(w.message).removeprefix(f"{path}: ") for w in caught
                                if issubclass(w.category, ArmrobotWarning)]
        return result
    except ArmrobotError as e:  # the engine's messages name the model: say which file too
        return TrialResult(str(path), 0, error=str(e) if str(path) in str(e) else f"{path}: {e}")
    except Exception as e:  # a file we could not foresee must not stop the batch either
        return TrialResult(str(path), 0, error=f"{path}: {type(e).__name__}: {e}")


def evaluate_job(job: tuple) -> TrialResult | None:
    """:func:`evaluate` of one job ``(path, model, as_condition, conditions, side[, robot[, plant[, view]]])``:
    the unit a batch (:mod:`.batch`: local processes or Dask) runs, a pure function of the job."""
    return evaluate(*job[:5], **job_options(job))


def evaluate_trials(files: list[Path], model: str, as_condition: int | None, conditions: tuple[int, ...],
                    side: str | None, robot: str = "own", plant: str | None = None, via_fmu: bool = False,
                    jobs: int = 1, dask: str | None = None, progress=None, view: bool = True, pool=None
                    ) -> tuple[list[TrialResult], list[TrialResult]]:
    """The study's chains over trial `files` as one batch (:func:`evaluate` per file, on `jobs`
    local processes or the Dask scheduler `dask`; `via_fmu`: the forward steps through FMUs):
    (the evaluated trials, the failed ones), each in file order. What ``armrobot verify`` and
    :func:`armrobot.verify` run. `view`: each result carries its run of the replay report; `pool`:
    local worker processes kept for later batches too (:func:`.batch.workers`), in place of `jobs`."""
    from . import batch

    if via_fmu:
        from .via_fmu import evaluate_job as job
    else:
        job = evaluate_job
    work = [(str(f), model, as_condition, tuple(conditions), side, robot, plant, view) for f in files]
    results = [r for r in batch.run(job, work, jobs, dask, progress, crashed_trial, pool) if r is not None]
    return [r for r in results if not r.error], [r for r in results if r.error]


def crashed_trial(job: tuple, why: str) -> TrialResult:
    """The result of a batch job (its first field the trial's path) whose process died running it
    (:func:`.batch.run`'s `crashed`): failed, naming the file and how the process ended."""
    return TrialResult(str(job[0]), 0, error=f"{job[0]}: the process evaluating this trial died ({why}); "
                                             "the other trials were evaluated")


def job_options(job: tuple) -> dict:
    """The optional fields of a verify job (``robot``, ``plant``, ``view``) as :func:`evaluate` keywords."""
    return dict(zip(("robot", "plant", "view"), job[5:]))


def _evaluate(path, model, as_condition, conditions, side, forward=None, robot="own", variant=None, plant_choice=None,
              view=False) -> TrialResult | None:
    """:func:`evaluate` without the safety net."""
    from armrobot.plant.reduced_plant import use

    from .conditions import CONDITIONS

    trial = read_trial(path, side)
    condition = trial.condition or as_condition
    if condition is None:
        raise TrialError(f"{path}: the file does not say its condition; use --as-condition N")
    if condition not in CONDITIONS:
        raise TrialError(f"{path}: condition {condition} is not one of 1–4")
    if condition not in conditions:
        return None
    angles = {k: trial.side_channel(k) for k in ("L1Ang", "L2Ang")}
    check_sampling(str(path), trial.time, DEFAULT_CUTOFF_HZ)  # the chains differentiate the angles
    plant = plants_for(trial, condition, model, robot, variant)
    use(plant, plant_choice)
    chain = CONDITIONS[condition](plant, trial.time, angles)
    if forward is not None:  # the forward step through FMUs (via_fmu.py)
        chain.simulated = forward(trial, plant, chain)
    for what, series in (("simulated angle", chain.simulated), ("robot torque", chain.robot_torques)):
        for name, values in series.items():
            bad = np.flatnonzero(~np.isfinite(np.asarray(values, dtype=float)))
            if bad.size:
                raise TrialError(f"{path}: the chain's {what} {name} is not a finite number at sample {bad[0]} "
                                 f"(t = {trial.time[bad[0]]:g} s)")
    result = TrialResult(str(path), condition)
    recorded = dict(zip(JOINTS, joint_angles(angles["L1Ang"], angles["L2Ang"], trial.side)))
    simulated = dict(zip(JOINTS, joint_angles(chain.simulated["L1Ang"], chain.simulated["L2Ang"], trial.side)))
    result.series = {"time": trial.time, "segment": trial.segment, "target": trial.target,
                     "angle": {j: (np.degrees(recorded[j]), np.degrees(simulated[j])) for j in JOINTS},
                     # for the replay report (armrobot.viewer): what was simulated, its robot angles, the hand's force
                     "model": plant.description, "robot": {"recorded": angles, "simulated": chain.simulated},
                     "force": chain.interaction}
    for j in JOINTS:
        rmse, pct, r = metrics(np.degrees(recorded[j]), np.degrees(simulated[j]))
        result.rows.append({"kind": "angle", "joint": j, "rmse": rmse, "pct_rmse": pct, "r": r})
    torque_channels = [f"M{k}Tor{x}" for k in (1, 2) for x in ("CMD", "FRC")]
    missing = [channel(trial.side, c) for c in torque_channels if not trial.has(c)]
    if condition in (1, 2) and missing:
        result.notes.append(f"no validation: missing channel(s) {', '.join(missing)}")
    elif condition in (1, 2):
        applied = [trial.side_channel(f"M{k}TorCMD") + trial.side_channel(f"M{k}TorFRC") for k in (1, 2)]
        rec_t = dict(zip(JOINTS, joint_torques(*applied, trial.side)))
        sim_t = dict(zip(JOINTS, joint_torques(chain.robot_torques["motor1"], chain.robot_torques["motor2"],
                                               trial.side)))
        result.series["torque"] = {j: (rec_t[j], sim_t[j]) for j in JOINTS}
        for j in JOINTS:
            rmse, pct, r = metrics(rec_t[j], sim_t[j])
            result.rows.append({"kind": "torque", "joint": j, "rmse": rmse, "pct_rmse": pct, "r": r})
    if view:
        from armrobot.viewer.reports import verification_view

        result.view = verification_view(result, plant)
    return result


def summarise(results: list[TrialResult]) -> dict:
    """{"verification"|"validation": {condition: {joint: {metric: {"mean", "sd"}}}}}."""
    out: dict = {"verification": {}, "validation": {}}
    for kind, section in (("angle", "verification"), ("torque", "validation")):
        for c in (1, 2, 3, 4):
            rows = [row for r in results if r.error is None and r.condition == c for row in r.rows if row["kind"] == kind]
            if not rows:
                continue
            out[section][str(c)] = {j: {m: stats([x[m] for x in rows if x["joint"] == j])
                                        for m in ("rmse", "pct_rmse", "r")} for j in JOINTS}
    return out


def stats(values: list[float]) -> dict:
    """{"mean", "sd" (sample SD, 0 for a single value), "n"} of one metric over trials, NaNs left out of mean and SD."""
    finite = np.asarray(values, dtype=float)
    finite = finite[~np.isnan(finite)]  # e.g. R of a signal that never moved: undefined, so NaN, without numpy's warning
    mean = float(finite.mean()) if finite.size else math.nan
    sd = (float(finite.std(ddof=1)) if finite.size > 1 else math.nan) if len(values) > 1 else 0.0
    return {"mean": mean, "sd": sd, "n": len(values)}

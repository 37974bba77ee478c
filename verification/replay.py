"""Replaying trials through a plant FMU and a controller (``armrobot replay``).

For each trial the plant FMU starts at the trial's first recorded angles and the
controller tracks the recording (its reference is the trial's angles and rates); the
system is co-simulated with armrobot's master (gauss-seidel, controller after the plant:
no delay, see :mod:`armrobot.cosim.master`) at the trial's sample period. Per trial:

* kind ``tracking``: co-simulated vs recorded joint angles (shoulder, elbow; deg):
  RMSE, %RMSE of the recorded range, Pearson R — verify's metrics;
* kind ``torque``: the controller's torques per output (N·m): ``peak`` = max |τ| and ``rms``;
* kind ``force``: the hand interaction force (plants with an arm; N): peak and RMS of each
  component ``x|y|z`` and of the magnitude.

``trials.csv`` has verify's columns ``file, condition, kind, joint, rmse, pct_rmse, r``
plus ``peak, rms`` (empty where they do not apply); ``summary.json`` holds mean ± SD per
kind, condition, joint and metric; one figure per condition shows recorded vs
co-simulated angles and the controller's torques (beside the recorded CMD + FRC, when
the file has them) of its first trial.

`--controller`: a kind armrobot builds per trial as a C FMU (``pd``, ``assist-as-needed``;
gains `kp`, `kd`), a controller ``.fmu`` (run as it is), or ``module:Class`` (built with
``trial=<file>``). Default gains: the pd controller's (:data:`armrobot.controllers.pd.KP`, ``KD``).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from armrobot.data.conventions import joint_angles
from armrobot.data.files import read_trial, trial_files
from armrobot.controllers.pd import KD, KP  # the pd defaults, also the gains of a controller built per trial
from armrobot.errors import ArmrobotError, check_out_folder, make_folder, written_together

from . import batch
from .report import (check_earlier, mean_sd, pyplot, remove_stale_figures, save_figure, write_summary,
                     write_trials_csv)
from .verification import JOINTS, TrialResult, crashed_trial, metrics, stats

KINDS = ("pd", "assist-as-needed")
REFERENCE_TOLERANCE = 0.5  # deg: a controller FMU's own reference this far from a trial's angles is not that trial's
METRICS = ("rmse", "pct_rmse", "r", "peak", "rms")  # trials.csv: verify's columns plus peak and rms
FIGURE_SUFFIX = "_replay.png"  # condition<N>_replay.png: one figure per condition
FIGURES = tuple(f"condition{c}{FIGURE_SUFFIX}" for c in (0, 1, 2, 3, 4))  # 0: trials that do not say their condition


def _controller(spec: str, trial_path: Path, kp: float, kd: float, folder: Path):
    """(source, kind) of the system component for controller `spec` and this trial."""
    from armrobot.cosim.system import FMU, PYTHON

    if spec in KINDS:
        from armrobot.controllers.assist import AssistAsNeeded
        from armrobot.controllers.pd import PD
        from armrobot.controllers.table import reference_from_trial
        from armrobot.fmu.controllers import build_controller_fmu

        reference = reference_from_trial(trial_path)
        twin = PD(reference, kp, kd) if spec == "pd" else AssistAsNeeded(reference, kd=kd)
        return str(build_controller_fmu(twin, folder / f"{spec.replace('-', '_')}.fmu", force=True)), FMU
    if spec.endswith(".fmu"):
        if not Path(spec).is_file():
            raise ArmrobotError(f"--controller {spec}: no such FMU")
        return str(Path(spec).resolve()), FMU
    if ":" in spec:
        from armrobot.cosim.components import _instantiate

        return _instantiate("controller", spec, {"trial": str(trial_path)}), PYTHON
    raise ArmrobotError(f"--controller {spec!r}: expected {' or '.join(KINDS)}, a .fmu file or module:Class")


def check_plant(plant: str | Path) -> bool:
    """Refuse a `plant` that is not a plant FMU (robot motor angles out, start angles as parameters)
    before any trial runs; returns whether it carries the subject's arm."""
    from armrobot.cosim.components import FMUComponent

    if not Path(plant).is_file():
        raise ArmrobotError(f"--plant {plant}: no such FMU")
    try:
        fmu = FMUComponent("plant", Path(plant))
    except ArmrobotError as e:
        raise ArmrobotError(f"--plant {plant}: {str(e).partition(': ')[2]}") from None
    needed = ("robot.motor1.phi", "robot.motor2.phi", "robot.shoulder.phi_start", "robot.elbow.phi_start")
    missing = [n for n in needed if n not in fmu.variables]
    if missing:
        raise ArmrobotError(f"--plant {plant}: not a plant FMU (no variable {missing[0]}; outputs "
                            f"{_listed(fmu.outputs())}); build one with `armrobot build-fmu`")
    return any(n.startswith(("arm.", "interaction.")) for n in fmu.variables)


def check_controller(spec: str, plant: str | Path) -> None:
    """Refuse a `--controller` that cannot run, before any trial: an unknown kind, a module:Class that
    does not import, a controller FMU none of whose outputs is an input of `plant`."""
    from armrobot.cosim.components import FMUComponent, python_class

    if spec in KINDS:
        return
    if spec.endswith(".fmu"):
        if not Path(spec).is_file():
            raise ArmrobotError(f"--controller {spec}: no such FMU")
        try:
            outputs = FMUComponent("controller", Path(spec)).outputs()
            inputs = FMUComponent("plant", Path(plant)).inputs()
        except ArmrobotError as e:
            raise ArmrobotError(f"--controller {spec}: {e}") from None
        if not set(outputs) & set(inputs):
            raise ArmrobotError(f"--controller {spec}: none of its outputs ({_listed(outputs)}) is an input of "
                                f"--plant {plant} ({_listed(inputs)})")
        return
    if ":" in spec:
        try:
            python_class("controller", spec)
        except ArmrobotError as e:
            raise ArmrobotError(f"--controller {spec}: {str(e).partition(': ')[2]}") from None
        return
    raise ArmrobotError(f"--controller {spec!r}: expected {' or '.join(KINDS)}, a .fmu file or module:Class")


def reference_mismatch(reference: dict[str, tuple[np.ndarray, np.ndarray]] | None, trial) -> float:
    """Largest difference (deg) over the trial's samples between a controller FMU's own
    `reference` (:func:`armrobot.fmu.controllers.built_in_reference`) and the trial's recorded
    motor angles (0 without one). Such a reference is a compiled-in table, not a parameter, so a
    replay cannot give the FMU the trial's: :func:`_warn_own_reference` tells the user."""
    worst = 0.0
    for m, angle in (("motor1", "L1Ang"), ("motor2", "L2Ang")):
        if f"robot.{m}" in (reference or {}):
            times, phi = reference[f"robot.{m}"]
            worst = max(worst, float(np.degrees(np.max(np.abs(np.interp(trial.time, times, phi)
                                                               - trial.side_channel(angle))))))
    return worst


def _listed(names: list[str], shown: int = 4) -> str:
    """The first `shown` of `names`, comma-separated, with the count of the rest (one line)."""
    rest = len(names) - shown
    return ", ".join(names[:shown]) + (f", … ({len(names)} in all)" if rest > 0 else "") if names else "none"


def replay_trial(path: str | Path, plant: str | Path, controller: str, kp: float = KP, kd: float = KD,
                 ordering: str = "gauss-seidel") -> TrialResult:
    """Co-simulate one trial's reach through the plant FMU and the controller; its metric rows and series."""
    from armrobot.cosim.master import simulate
    from armrobot.cosim.system import FMU, ComponentSpec, System
    from armrobot.cosim.wiring import wire_by_name
    from armrobot.fmu.controllers import built_in_reference

    path = Path(path)
    trial = read_trial(path)
    l1, l2 = trial.side_channel("L1Ang"), trial.side_channel("L2Ang")
    shoulder, elbow = joint_angles(l1, l2, trial.side)
    start = {"robot.shoulder.phi_start": float(shoulder[0]), "robot.elbow.phi_start": float(elbow[0]),
             "side": trial.side}
    step = float(np.median(np.diff(trial.time)))
    with tempfile.TemporaryDirectory() as tmp:
        source, kind = _controller(controller, path, kp, kd, Path(tmp))
        specs = [ComponentSpec("plant", str(plant), FMU, start), ComponentSpec("controller", source, kind)]
        system = System(path.stem, specs, wire_by_name(specs), float(trial.time[0]))
        result = simulate(system, float(trial.time[-1]), step, ordering)
    simulated = {m: np.interp(trial.time, result.times, result.column(f"plant.robot.{m}.phi"))
                 for m in ("motor1", "motor2")}
    sim = dict(zip(JOINTS, joint_angles(simulated["motor1"], simulated["motor2"], trial.side)))
    rec = {"shoulder": shoulder, "elbow": elbow}
    out = TrialResult(str(path), trial.condition or 0)
    out.series = {"time": trial.time, "angle": {j: (np.degrees(rec[j]), np.degrees(sim[j])) for j in JOINTS},
                  "torque": {}, "segment": trial.segment, "target": trial.target,
                  # the file's own robot parameters, which the plant FMU's robot stands in for (plant_lines)
                  "own_parameters": bool(trial.metadata.get("robot_parameters")),
                  # a controller .fmu runs as it is: how far its built-in reference is from this trial (deg)
                  "own_reference": reference_mismatch(built_in_reference(controller), trial)
                  if controller.endswith(".fmu") else 0.0,
                  # for the replay report (armrobot.viewer): the robot angles, recorded and co-simulated
                  "side": trial.side, "robot": {"recorded": {"L1Ang": l1, "L2Ang": l2},
                                                "simulated": {"L1Ang": simulated["motor1"], "L2Ang": simulated["motor2"]}}}
    for j in JOINTS:
        rmse, pct, r = metrics(np.degrees(rec[j]), np.degrees(sim[j]))
        out.rows.append({"kind": "tracking", "joint": j, "rmse": rmse, "pct_rmse": pct, "r": r})
    for name in result.names:
        if name.startswith("controller.") and name.endswith(".tau"):
            tau = result.column(name)
            joint = name[len("controller."):-len(".tau")]
            out.series["torque"][joint] = (result.times, tau)
            out.rows.append({"kind": "torque", "joint": joint, **_peak_rms(tau)})
    for k in (1, 2):  # the recorded applied torques, where the file has them (Kinarm: CMD + FRC)
        if trial.has(f"M{k}TorCMD") and trial.has(f"M{k}TorFRC"):
            out.series.setdefault("recorded_torque", {})[f"robot.motor{k}"] = (
                trial.time, trial.side_channel(f"M{k}TorCMD") + trial.side_channel(f"M{k}TorFRC"))
    forces = [f"plant.interaction.force.{a}" for a in "xyz"]
    if all(f in result.names for f in forces):
        parts = {a: result.column(f) for a, f in zip("xyz", forces)}
        out.series["force"] = (result.times, dict(parts))
        parts["magnitude"] = np.sqrt(sum(v ** 2 for v in parts.values()))
        out.rows += [{"kind": "force", "joint": a, **_peak_rms(v)} for a, v in parts.items()]
    return out


def replay_job(job: tuple) -> TrialResult:
    """:func:`replay_trial` of one job ``(path, plant, controller, kp, kd, ordering)``, a pure function
    of the job (the unit :mod:`.batch` runs on local processes or Dask); a refused trial is returned
    with its ``error`` naming the file, so that it does not stop the batch."""
    path = job[0]
    try:
        return replay_trial(*job)
    except ArmrobotError as e:
        return TrialResult(str(path), 0, error=f"{path}: {e}")


def _peak_rms(values: np.ndarray) -> dict:
    return {"peak": float(np.max(np.abs(values))), "rms": float(np.sqrt(np.mean(values ** 2)))}


def summarise(results: list[TrialResult]) -> dict:
    """{kind: {condition: {joint: {metric: {"mean", "sd", "n"}}}}} over the trials."""
    groups: dict = {}
    for res in results:
        for row in res.rows:
            per = groups.setdefault(row["kind"], {}).setdefault(str(res.condition), {}).setdefault(row["joint"], {})
            for metric in METRICS:
                if metric in row:
                    per.setdefault(metric, []).append(row[metric])
    return {kind: {c: {j: {m: stats(v) for m, v in ms.items()} for j, ms in js.items()} for c, js in cs.items()}
            for kind, cs in groups.items()}


def figures(out: Path, results: list[TrialResult]) -> list[Path]:
    """Per condition: recorded (solid) vs co-simulated (dashed) joint angles and the torques, first trial."""
    plt = pyplot()
    written = []
    for c in sorted({r.condition for r in results}):
        r = next(x for x in results if x.condition == c)
        fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
        t = r.series["time"]
        for k, j in enumerate(JOINTS):
            rec, sim = r.series["angle"][j]
            axes[0, k].plot(t, rec, "-", lw=2, label="recorded")
            axes[0, k].plot(t, sim, "--", lw=1.5, label="co-simulated")
            axes[0, k].set_ylabel(f"{j} angle (deg)")
            axes[0, k].set_title(f"{j}: tracking", fontsize=9)
        names = list(r.series["torque"])
        for k, ax in enumerate(axes[1]):
            for name in names[k::2]:
                if name in r.series.get("recorded_torque", {}):
                    ax.plot(*r.series["recorded_torque"][name], "-", lw=2, label=f"{name}, recorded CMD + FRC")
                times, tau = r.series["torque"][name]
                ax.plot(times, tau, "--", lw=1.5, label=f"{name}, co-simulated")
            ax.set_ylabel("torque (N·m)")
            ax.set_xlabel("time (s)")
            ax.legend(fontsize=8)
        axes[0, 0].legend(fontsize=8)
        for ax in axes.flat:
            ax.grid(alpha=0.3)
        written.append(save_figure(fig, f"Condition {c}: replay of {Path(r.file).name}",
                                   out / f"condition{c}{FIGURE_SUFFIX}"))
    return written


def replay(paths: list, plant: str | Path, controller: str, out: str | Path = "out/replay", force: bool = False,
           kp: float = KP, kd: float = KD, ordering: str = "gauss-seidel", processes: int = 1,
           dask: str | None = None, report: bool = True) -> int:
    """The ``replay`` command: every trial (on `processes` local processes or the Dask scheduler
    `dask`, :func:`.batch.run`), then trials.csv, summary.json and the figures in `out`.
    A trial that fails is reported by name and the others are finished (exit status 2); when
    none succeeds, nothing is written (an earlier replay's results are kept) and ArmrobotError
    says so. `report`: also the interactive replay report, report.html (:mod:`armrobot.viewer`)."""
    from armrobot.viewer import REPORT, report_of_replay

    out = Path(out)
    check_out_folder(out)
    with_arm = check_plant(plant)
    check_controller(controller, plant)
    check_earlier(out, force, lambda name: name.endswith(FIGURE_SUFFIX) or name == REPORT, "replay")
    files = trial_files(paths, exclude=out)
    if not files:
        raise ArmrobotError(f"no trial files in {', '.join(map(str, paths))}")
    from armrobot.progress import bar_of

    print(plant_lines(plant)[0])
    jobs = [(str(f), str(plant), controller, kp, kd, ordering) for f in files]
    done = batch.run(replay_job, jobs, processes, dask,
                     bar_of("replay", "trial", len(jobs)), crashed_trial)
    results = [r for r in done if r.error is None]
    failed = [r.error for r in done if r.error is not None]
    batch.require_success(len(results), failed, f"no trial replayed: all {len(failed)} failed; nothing written to {out}")
    make_folder(out, f"--out {out}")
    summary = summarise(results)
    with written_together():  # the earlier replay's files are replaced together or not at all
        write_trials_csv(out / "trials.csv", results, METRICS)
        write_summary(out / "summary.json", summary)
        written = figures(out, results)
    stale = remove_stale_figures(out, written, FIGURES)
    for line in table(summary):
        print(line)
    print(f"{len(results)} trial(s) replayed; wrote {out / 'trials.csv'}, {out / 'summary.json'} and "
          f"{len(written)} figure(s)" + (f"; removed {len(stale)} figure(s) of the earlier replay" if stale else ""))
    if report:
        print(f"wrote {report_of_replay(results, out, plant)} (the replay report: open it in a browser)")
    _warn_own_reference(controller, results)
    for line in plant_lines(plant, results)[1:]:
        print(f"armrobot: warning: {line}", file=sys.stderr)
    coupled = [r for r in results if r.condition in (2, 3, 4)]
    if coupled and not with_arm:  # the arm's loads are missing from such a replay
        print(f"armrobot: warning: {len(coupled)} trial(s) of conditions 2-4 (arm coupled, e.g. "
              f"{Path(coupled[0].file).name}) replayed through the robot-only --plant {plant}: the arm's loads are "
              f"left out (build the plant with `armrobot build-fmu --model ROBOT+arm`)", file=sys.stderr)
    batch.report_errors(failed)
    return 2 if failed else 0


def plant_lines(plant: str | Path, results: list[TrialResult] = ()) -> list[str]:
    """What a replay does with the plant FMU, said before the run (the first line) and after it
    (the rest, warnings, from the trials' results): every trial runs on the FMU's own robot, with
    its ``side`` parameter set to the trial's side; the trial files' own robot parameters (which
    verify uses) are not used."""
    from fmpy import read_model_description

    md = read_model_description(str(plant))
    built = next((v.start for v in md.modelVariables if v.name == "side"), "right")
    lines = [f"replay: plant {plant}: {md.modelName} (its own robot), built for the {built} side; each trial runs with "
             "the FMU's side parameter set to the trial's side"]
    own = [r for r in results if r.series.get("own_parameters")]
    if own:
        lines.append(f"{len(own)} of {len(results)} trial file(s) (e.g. {Path(own[0].file).name}) carry their own robot "
                     f"parameters, which replay does not use: each ran on the plant FMU's robot ({md.modelName}); "
                     "`armrobot verify` uses a file's own parameters")
    return lines


def _warn_own_reference(controller: str, results: list[TrialResult]) -> None:
    """One warning line when a controller FMU tracked its own built-in reference, not the trials'."""
    off = {r.file: r.series["own_reference"] for r in results if r.series["own_reference"] > REFERENCE_TOLERANCE}
    if off:
        first = next(iter(off))
        print(f"armrobot: warning: --controller {controller} follows the reference built into it, not the trial's: "
              f"it is up to {max(off.values()):.3g}° from the recorded angles in {len(off)} of {len(results)} "
              f"trial(s) (e.g. {Path(first).name}), so the tracking errors measure that difference; replay with "
              f"--controller pd or assist-as-needed (built per trial from its reference) or build the FMU for the "
              f"trial (`armrobot build-controller-fmu KIND --trial {first}`)",
              file=sys.stderr)


def table(summary: dict) -> list[str]:
    """Tracking RMSE (deg) and peak torque (N·m) per condition and joint, mean ± SD."""
    lines = [f"{'cond':>4} {'kind':9} {'joint':16} {'n':>3} {'RMSE deg / peak N·m|N':>22} {'R / RMS N·m|N':>18}"]
    for kind, first, second in (("tracking", "rmse", "r"), ("torque", "peak", "rms"), ("force", "peak", "rms")):
        for c, joints in sorted(summary.get(kind, {}).items()):
            for j, st in joints.items():
                a, b = st[first], st[second]
                lines.append(f"{c:>4} {kind:9} {j:16} {a['n']:>3} {mean_sd(a, 4, 7):>22} {mean_sd(b, 4, 6):>18}")
    return lines

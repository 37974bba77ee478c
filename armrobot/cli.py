"""The `armrobot` command: argument parsing, printing and exit codes only.

Exit status: 0 success, 1 an audit or check that failed, 2 bad input (the
one-line message names the file, field, channel, sample or constraint).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from armrobot.errors import ArmrobotError, AssemblyError, DescriptionError, check_out_folder, check_output_file, make_folder

SIDES = ("right", "left")
USER_HELP = """\
Closed-chain models of a Kinarm exoskeleton robot and a human arm: audit a model's
degrees of freedom, compute the torques of a recorded reach (inverse) or the motion
under torques (forward), replay trials through the study's verification pipeline,
and build co-simulation FMUs. Models are bundled names (kinarm-exo, kinarm-exo-4link,
arm, kinarm-exo+arm, kinarm-exo-4link+arm) or description files (.json)."""
USER_EPILOG = """\
examples:
  armrobot dof --all                                  audit every bundled model
  armrobot params kinarm-exo --out p.json             the robot's parameters, to edit
  armrobot inverse --model kinarm-exo --trial reach.csv --out torques.csv
  armrobot verify my_session/ --dask local            the study's Tables 4 and 5
  armrobot build-fmu --model kinarm-exo --arm passive --out Plant.fmu

`armrobot COMMAND --help` describes a command. Angles in rad, SI units. Exit status:
0 done, 1 an audit or check failed, 2 bad input (a one-line message says what)."""


def _subject(args):
    from armrobot.models.arms.anthropometry import Subject

    given = {k: getattr(args, k) for k in ("sex", "height", "mass") if getattr(args, k) is not None}
    lengths = tuple((k, v) for k, v in (("upper_arm", args.upper_arm), ("forearm", args.forearm),
                                        ("hand", args.hand)) if v is not None)
    return Subject(**given, lengths=lengths)  # the options not given keep Subject's defaults (the study's subject)


def _model(args, name: str | None = None, side: str | None = None):
    from armrobot.models import model

    name = name or args.model
    if not name:
        also = " or --all" if hasattr(args, "all") else ""
        raise ArmrobotError(f"{args.command}: give a MODEL{also}; bundled models: {', '.join(library_names())}")
    desc = model(name, side or args.side, args.params, _subject(args), args.passive_moments)
    _note_changes(args.params, name)
    return desc


def library_names() -> list[str]:
    """Names of the bundled models, for usage messages."""
    from armrobot.models import library

    return library.names()


def _note_changes(params: Path | None, name: str) -> None:
    """A partial --params set keeps the other bundled values: say which names it changed."""
    from armrobot.models import library

    if params is not None:
        changed = library.parameter_changes(name, params)
        print(f"armrobot: note: {params}: {len(changed)} parameter(s) changed from the bundled set"
              + (f": {', '.join(changed)}" if changed else ""), file=sys.stderr)


def _plant(desc):
    from armrobot.plant.system import Plant

    return Plant(desc)


@contextmanager
def _naming(path):
    """Errors and warnings about a file's data name the file (the engine's own messages name the
    model); a DescriptionError is the model's, reported under its own name (its file, for a
    description file)."""
    from armrobot.errors import ArmrobotWarning

    caught: list = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ArmrobotWarning)
            yield
    except ArmrobotError as e:
        if str(path) in str(e) or isinstance(e, DescriptionError):
            raise
        raise type(e)(f"{path}: {e}") from None
    finally:  # outside the recording: shown as warnings are (one armrobot: warning: line each)
        for w in caught:
            message = str(w.message)
            if issubclass(w.category, ArmrobotWarning) and str(path) not in message:
                message = f"{path}: {message}"
            warnings.showwarning(message, w.category, w.filename, w.lineno)


def cmd_dof(args) -> int:
    from armrobot.models import library
    from armrobot.plant.audit import audit

    # neither MODEL nor --all: _model's usage line ("dof: give a MODEL or --all; bundled models: ...")
    targets = [(n, s) for n in library.names() for s in SIDES] if args.all else [(args.model, args.side)]
    failed = []
    for name, side in targets:
        result = audit(_model(args, name, side))
        print("\n".join(result.lines()))
        print()
        if result.assembly_error:
            raise AssemblyError(result.assembly_error)
        if not result.consistent:
            failed.append(f"{name} ({side})")
    if len(targets) > 1:
        models = len({n for n, _ in targets})
        print(f"dof: {len(targets)} audits ({models} models, both sides): "
              + (f"{len(targets) - len(failed)} consistent, {len(failed)} INCONSISTENT: {', '.join(failed)}"
                 if failed else "all consistent"))
    return 1 if failed else 0


def cmd_inverse(args) -> int:
    from armrobot import api
    from armrobot.data import csvfile
    from armrobot.data.files import read_trial
    from armrobot.data.trial import recorded_angles
    from armrobot.progress import meter

    check_output_file(args.out, args.force)  # before the work, not after it
    desc = _model(args)
    trial = read_trial(args.trial, args.side)  # by suffix, as verify reads it
    with _naming(args.trial), meter(f"inverse: {trial.time.size} samples", "sample") as progress:
        columns = {"time": trial.time, **api.inverse(desc, trial.time, *recorded_angles(trial), args.cutoff,
                                                     args.convention, args.plant, progress)}
    csvfile.write(args.out, columns, args.force)
    print(f"wrote {args.out}: {trial.time.size} samples, columns {', '.join(columns)}")
    return 0


def cmd_forward(args) -> int:
    from armrobot import api
    from armrobot.data import csvfile
    from armrobot.data.files import read_trial
    from armrobot.data.trial import channel, check_sampling, recorded_angles
    from armrobot.plant.replay import trial_start
    from armrobot.progress import meter

    check_output_file(args.out, args.force)  # before the work, not after it
    desc = _model(args)
    table = csvfile.read(args.torques, args.side)
    torques = {k: table.get(f"{k}_torque") for k in ("motor1", "motor2")}
    start = None
    if args.trial:
        trial = read_trial(args.trial, args.side)  # by suffix, as verify reads it
        angles, rates, _ = recorded_angles(trial)
        with _naming(args.trial):
            if not rates:  # the start rates from the smoothing spline
                check_sampling(str(args.trial), trial.time, args.cutoff)
            start = trial_start(trial.time, angles, rates, args.cutoff)
    with _naming(args.torques), meter(f"forward: {table.time.size} samples", "step") as progress:
        outputs = api.forward(desc, table.time, torques, start, convention=args.convention, plant=args.plant,
                              progress=progress)
    columns = {"time": table.time, channel(args.side, "L1Ang"): outputs["L1Ang"],
               channel(args.side, "L2Ang"): outputs["L2Ang"],
               "shoulder_angle": outputs["shoulder_angle"], "elbow_angle": outputs["elbow_angle"]}
    csvfile.write(args.out, columns, args.force)
    print(f"wrote {args.out}: {table.time.size} samples")
    return 0


def cmd_roundtrip(args) -> int:
    """Inverse -> forward on a generated 1 s minimum-jerk reach; prints the angle error."""
    from armrobot.data.reach import kinarm_reach
    from armrobot.data.trial import channel
    from armrobot.models import library
    from armrobot.plant.reduced_plant import use
    from armrobot.plant.replay import initial_state, motion_from_torques, motor_torques, trial_start

    targets = [(n, args.side) for n in library.names()] if args.all or not args.model else [(args.model, args.side)]
    targets = [(n, s) for n, s in targets if n != "arm"]
    if not targets:
        raise ArmrobotError("roundtrip: the arm alone has no robot motors; use a robot or ROBOT+arm model")
    worst = 0.0
    for name, side in targets:
        desc = _model(args, name, side)
        plant = _plant(desc)
        which = use(plant, args.plant).split("plant: ")[1].split()[0]  # reduced or full
        reach = kinarm_reach(side=side)
        t = reach["time"]
        angles = {k: reach[channel(side, k)] for k in ("L1Ang", "L2Ang")}
        t0 = time.perf_counter()
        _, torques = motor_torques(plant, t, angles, cutoff_hz=args.cutoff)
        t1 = time.perf_counter()
        start = initial_state(plant, *trial_start(t, angles, None, args.cutoff))
        _, out = motion_from_torques(plant, t, {k: torques[k] for k in ("motor1", "motor2")}, start)
        t2 = time.perf_counter()
        errs = {k: float(np.degrees(np.sqrt(np.mean((out[k] - angles[k]) ** 2)))) for k in angles}
        worst = max(worst, *errs.values())
        print(f"{name} ({side}, {which} plant): 1 s minimum-jerk reach at 1 kHz, inverse {t1 - t0:.3f} s, forward "
              f"{t2 - t1:.3f} s; "
              f"RMSE L1Ang {errs['L1Ang']:.2e} deg, L2Ang {errs['L2Ang']:.2e} deg; "
              f"peak |T1| {np.abs(torques['motor1']).max():.3f} N·m, |T2| {np.abs(torques['motor2']).max():.3f} N·m")
    return 0 if worst <= args.tolerance else 1


def cmd_verify(args) -> int:
    """Replay trials through the study's chains; print Tables 4 and 5; write trials.csv, summary.json, figures."""
    from armrobot.progress import bar_of, stage
    from armrobot.verification import batch, report
    from armrobot.verification.verification import check_robot, evaluate_trials, summarise, trial_selection
    from armrobot.viewer import REPORT, report_of_verification

    try:
        conditions = tuple(int(c) for c in args.conditions.split(","))
    except ValueError:
        conditions = ()
    if not conditions or not set(conditions) <= {1, 2, 3, 4}:
        raise ArmrobotError(f"--conditions: expected numbers from 1 to 4 separated by commas, got {args.conditions!r}")
    check_robot(args.robot, "--robot")
    out = Path(args.out)
    check_out_folder(out)
    files, note = trial_selection(args.paths or None, exclude=out)  # no PATHS at all: the bundled set, said so
    if not files:
        raise ArmrobotError(f"no trial files (.c3d, .csv, .mot, .sto) in {', '.join(map(str, args.paths))}")
    report.check_earlier(out, args.force, lambda name: report.verify_figure(name) or name == REPORT)
    print(report.setup_line(args.robot, args.model, args.plant, args.via_fmu))
    if note:
        print(note)
    with batch.workers(args.jobs, args.dask) as pool:  # the trials', then the figures' (None: Dask's, then here)
        good, failed = evaluate_trials(files, args.model, args.as_condition, conditions, args.side, args.robot,
                                       args.plant, args.via_fmu, args.jobs, args.dask,
                                       bar_of("verify", "trial", len(files)), view=not args.no_report, pool=pool)
        batch.require_success(len(good), [r.error for r in failed], _nothing_evaluated(len(files), len(failed),
                                                                                     conditions, out))
        make_folder(out, f"--out {out}")
        summary = summarise(good)
        print()
        for section in ("verification", "validation"):
            if summary[section]:
                print("\n".join(report.table(summary, section)))
                print()
        if args.via_fmu:
            from armrobot.verification.via_fmu import comparison

            print("\n".join(comparison(good)))
            print()
        with stage("verify: tables and figures"):
            written, stale = report.write_results(out, good, summary, pool and pool.run)
    print(f"{len(good)} trial(s) evaluated; wrote {written[0]}, {written[1]} and {len(written) - 2} figure(s) in {out}"
          + (f"; removed {len(stale)} figure(s) of the earlier run" if stale else ""))
    if not args.no_report:
        with stage("verify: replay report"):
            path = report_of_verification(good, out, report.setup_line(args.robot, args.model, args.plant,
                                                                       args.via_fmu))
        print(f"wrote {path} (the replay report: open it in a browser)")
    for r in good:
        for note in r.notes:
            print(f"armrobot: note: {r.file}: {note}", file=sys.stderr)
    batch.report_warnings(good)
    batch.report_errors(r.error for r in failed)
    return 2 if failed else 0


def _nothing_evaluated(files: int, failed: int, conditions: tuple[int, ...], out: Path) -> str:
    """The one line of a verify run in which no trial was evaluated: why, and that `out` was not written."""
    why = (f"all {failed} trial(s) of condition(s) {','.join(map(str, conditions))} failed (above)" if failed else
           f"none of the {files} trial file(s) is of condition(s) {','.join(map(str, conditions))} (--conditions)")
    return f"no trial evaluated: {why}; nothing written to {out}"


def cmd_generate_data(args) -> int:
    from armrobot.progress import bar_of
    from armrobot.verification.synthetic import bundled_dir, generate

    out = Path(args.out) if args.out else bundled_dir()
    check_out_folder(out)
    written = generate(out, args.force, progress=bar_of("generate", "trial"))
    print(f"wrote {len(written)} synthetic trials to {out}")
    return 0


def _subject_options(args) -> list[str]:
    """The subject options given other than at the model's default subject (--sex, --height, ...)."""
    from armrobot.models.arms.anthropometry import Subject

    default = Subject()
    given = [f"--{o}" for o in ("sex", "height", "mass") if getattr(args, o) not in (None, getattr(default, o))]
    return given + [f"--{o.replace('_', '-')}" for o in ("upper_arm", "forearm", "hand") if getattr(args, o) is not None]


def cmd_build_fmu(args) -> int:
    from armrobot.fmu.builder import arm_line, build_arm, build_fmu, plant_inside, runtime_of

    arm, built = args.arm, build_arm(args.model, args.arm)
    if args.passive_moments:  # the other commands' way of asking for the relaxed arm
        if arm not in (None, "passive"):
            raise ArmrobotError(f"build-fmu: --passive-moments means --arm passive; it cannot go with --arm {arm}")
        if built == "none":  # never adds the arm on its own
            raise ArmrobotError(f"build-fmu: --passive-moments needs an arm: use --model {args.model}+arm or --arm "
                                "passive")
        arm = "passive"
    given = _subject_options(args)
    if given and built is None:
        raise ArmrobotError(f"build-fmu: {given[0]}: {args.model} is a description file, its arm (if any) is built "
                            "for the subject it records")
    if given and built == "none":
        robot = args.model.removesuffix("+arm")
        raise ArmrobotError(f"build-fmu: {given[0]} is a subject option, and {args.model} is the robot alone: use "
                            f"--model {robot}+arm or --arm passive|active")
    path = build_fmu(args.model, args.out, args.side, arm, args.fmi, args.params, args.force,
                     _subject(args) if built in ("passive", "active") else None, args.plant, _platforms(args),
                     args.runtime)
    _note_changes(args.params, args.model)
    print(f"wrote {path} (FMI {args.fmi}.0 co-simulation, {args.model}, {args.side}, "
          f"arm: {arm_line(args.model, arm, path)})")
    print(plant_inside(path))
    print(runtime_of(path))
    return 0


def _platforms_option(s) -> None:
    s.add_argument("--platforms", default="all",
                   help="the binaries the FMU holds: all (default: Linux, Windows and macOS, x86-64 and arm64 as "
                        "the FMI version names them; cross-compiled with Zig), host (this machine's only: a C "
                        "compiler is enough) or a comma-separated list of x86_64-linux, aarch64-linux, "
                        "x86_64-windows, x86_64-darwin, aarch64-darwin; the C sources always go along")


def _platforms(args):
    """--platforms: 'all', 'host' or a comma-separated list of platform names."""
    return args.platforms if args.platforms in ("all", "host") else args.platforms.split(",")


def cmd_draw(args) -> int:
    from armrobot.errors import refuse_overwrite
    from armrobot.models.drawing import check_format, draw
    from armrobot.plant.assembly import Assembler

    desc = _model(args)
    check_format(args.out)  # before the plant is built and assembled and the linkage drawn
    refuse_overwrite(args.out, args.force)
    plant = _plant(desc)
    assembler = Assembler(plant, desc.independent_coordinates)
    q, _ = assembler.positions(plant.default_coordinates()[assembler.prescribed])
    draw(desc, dict(zip(plant.names, q)), args.out, args.force)
    print(f"wrote {args.out}")
    return 0


def cmd_view(args) -> int:
    from armrobot import api

    desc = _model(args)
    with _naming(args.run or args.trial or args.out):
        path = api.view(desc, args.trial, args.run, args.out, args.force, cutoff_hz=args.cutoff)
    print(f"wrote {path} (open it in a browser: it needs no server and no network)")
    return 0


def cmd_describe(args) -> int:
    from armrobot.models import save

    desc = _model(args)
    save(desc, args.out, args.force)
    print(f"wrote {args.out}")
    return 0


def cmd_export_modelica(args) -> int:
    desc = _model(args)
    if args.flat:
        from armrobot.export.modelica_flat import write_flat

        print(f"wrote {write_flat(desc, args.out, args.force)} (flat Modelica model of the exact reduced plant)")
        return 0
    from armrobot.export.modelica import export_modelica

    files = export_modelica(desc, args.out, args.force)
    print(f"wrote {len(files)} file(s) to {args.out} (Modelica package, MSL 4.0.0 MultiBody)")
    return 0


def cmd_export_osim(args) -> int:
    from armrobot.export.opensim_model import export_osim

    print(f"wrote {export_osim(_model(args), args.out, args.force)} (OpenSim 4 model)")
    return 0


def cmd_import_osim(args) -> int:
    from armrobot.errors import refuse_overwrite
    from armrobot.export.opensim_import import arm_note, import_osim

    refuse_overwrite(args.out, args.force)  # before OpenSim reads the model
    like = _model(args) if args.model else None  # the model the file was exported from
    desc = import_osim(args.osim, args.out, args.force, like)
    print(f"wrote {args.out} ({desc.name}: {len(desc.bodies)} bodies, {len(desc.joints)} joints, "
          f"{len(desc.constraints)} loop constraints, {len(desc.actuators)} actuators)")
    note = arm_note(args.osim, desc, args.model)
    if note:
        print(f"armrobot: note: {note}", file=sys.stderr)
    return 0


def cmd_sweep(args) -> int:
    """The verification pipeline over a grid of model variants; one table (sweep.csv)."""
    from armrobot.errors import refuse_overwrite
    from armrobot.progress import bar_of
    from armrobot.verification import batch, sweep
    from armrobot.verification.verification import trial_selection

    spec = sweep.read_spec(args.spec)
    out = Path(args.out)
    check_out_folder(out)
    target = out / "sweep.csv"
    refuse_overwrite(target, args.force)
    with _naming(f"{args.spec}: trials"):
        files, note = trial_selection(spec.trials, exclude=out, where="trials")  # no field: the bundled set
    if not files:
        raise ArmrobotError(f"{args.spec}: no trial files (.c3d, .csv, .mot, .sto) in "
                            f"{', '.join(spec.trials or ['the bundled set'])}")
    if note:
        print(note)
    points = len(spec.points())  # an empty grid is one point: the nominal model
    runs = points * len(files)
    rows = sweep.run(spec, files, args.jobs, args.dask, bar_of("sweep", "run", runs))
    good = [(p, r) for p, r in rows if not r.error]
    batch.require_success(len(good), [r.error for _, r in rows],
                          f"no run succeeded: all {len(rows)} run(s) failed (above); nothing written to {out}")
    make_folder(out, f"--out {out}")
    count = sweep.write_table(target, list(spec.grid), good, args.force)
    print("\n".join(sweep.summary_lines(list(spec.grid), good)))
    print(f"{len(good)} run(s) of {points} point(s) × {len(files)} trial file(s); "
          f"wrote {target} ({count} rows)")
    batch.report_warnings(r for _, r in good)
    batch.report_errors(r.error for _, r in rows if r.error)
    return 2 if len(good) < len(rows) else 0


def cmd_params(args) -> int:
    """Write (or print) a robot's full parameter set with units, ranges and descriptions."""
    import json

    from armrobot.models import library
    from armrobot.models.robots import params as P

    data = library.parameter_template(args.model)
    count = len(data[P.ABOUT])
    if args.out is None:
        print(json.dumps(data, indent=1))
        return 0
    P.write(args.out, data, args.force)
    print(f"wrote {args.out}: the {count} parameters of {args.model} with units, ranges and descriptions; "
          f"edit it (or keep only what you change) and pass it with --params")
    return 0


def _reference(args):
    """The reference of a pd / assist-as-needed controller: a trial file or a centre-out target."""
    from armrobot.controllers.table import minimum_jerk_reference, reference_from_trial

    if args.trial:
        return reference_from_trial(args.trial, args.feedforward)
    if args.feedforward:
        raise ArmrobotError("--feedforward goes with --trial (the torques of that trial's reach)")
    from armrobot.controllers.table import joined
    from armrobot.verification.synthetic import TARGETS, robot_parameters, targets

    if not 1 <= args.target <= TARGETS:
        raise ArmrobotError(f"--target {args.target}: the study's targets are 1..{TARGETS}")
    neutral, goal = (0.0, np.pi / 2), targets(robot_parameters())[args.target - 1]
    out = minimum_jerk_reference(neutral, goal, args.duration, side=args.side)
    back = minimum_jerk_reference(goal, neutral, args.duration, side=args.side)
    return {"out": out, "in": back, "both": joined(out, back)}[args.segment]


def controller_of(args):
    """The Python controller of a build-controller-fmu command line (the FMU's twin)."""
    from armrobot.controllers.assist import KD as ASSIST_KD
    from armrobot.controllers.assist import AssistAsNeeded
    from armrobot.controllers.pd import KD, PD
    from armrobot.controllers.table import torque_table
    from armrobot.controllers.torques import ROBOT_OUTPUTS, Passive, Share, TorqueReplay

    if args.kind in ("torque-replay", "share") and not args.torques:
        raise ArmrobotError(f"build-controller-fmu {args.kind}: give --torques CSV")
    if args.kind == "pd":
        return PD(_reference(args), args.kp, KD if args.kd is None else args.kd)
    if args.kind == "assist-as-needed":
        return AssistAsNeeded(_reference(args), ASSIST_KD if args.kd is None else args.kd, args.lam, args.gain,
                              args.forgetting, args.grid)
    outputs = tuple(args.outputs.split(",")) if args.outputs else None
    if args.kind == "torque-replay":
        return TorqueReplay(torque_table(args.torques), outputs=outputs, delay=args.delay)
    if args.kind == "share":
        return Share(torque_table(args.torques), share=args.share, outputs=outputs, delay=args.delay)
    return Passive(outputs or ROBOT_OUTPUTS)


def cmd_build_controller_fmu(args) -> int:
    from armrobot.fmu.controllers import build_controller_fmu

    controller = controller_of(args)
    path = build_controller_fmu(controller, args.out, args.fmi, args.force, _platforms(args))
    print(f"wrote {path} (FMI {args.fmi}.0 co-simulation, {args.kind}: inputs {', '.join(controller.inputs) or '-'}; "
          f"outputs {', '.join(controller.outputs)})")
    return 0


def _pythons(args) -> list:
    from armrobot.cosim.system import parse_parameters

    return [(items[0], parse_parameters(items[1:], f"--python {items[0]}")) for items in (args.python or [])]


def _cosim_warnings(command):
    """Run `command()`, printing each co-simulation warning it gives as one ``armrobot: warning:`` line."""
    import warnings

    from armrobot.cosim.system import CosimWarning

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CosimWarning)
            return command()
    finally:  # out of the recording: a warning shown in it would be recorded again, and shown, forever
        for w in caught:
            if issubclass(w.category, CosimWarning):
                print(f"armrobot: warning: {w.message}", file=sys.stderr)
            else:
                warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def cmd_system(args) -> int:
    from armrobot.api import system_with, write_ssp

    if not args.fmu and not args.python:
        raise ArmrobotError("system: give components with --fmu FILE and/or --python module:Class")
    system, carried = system_with(args.fmu or [], _pythons(args), args.out.stem, args.stop_time, args.step,
                                  args.set or [])
    _cosim_warnings(lambda: write_ssp(system, args.out, args.force, version=args.ssp_version))
    experiment = ", ".join(f"{what} {getattr(system, key):g} s"
                           + (f" ({carried[key]}'s DefaultExperiment)" if key in carried else "")
                           for what, key in (("stop time", "stop_time"), ("step", "step_size"))
                           if getattr(system, key) is not None)
    print(f"wrote {args.out} (SSP {args.ssp_version}): {len(system.components)} component(s) "
          f"({', '.join(c.name for c in system.components)}), {len(system.connections)} connection(s); "
          f"default experiment: {experiment or 'none'}")
    return 0


def cmd_cosim(args) -> int:
    from armrobot import viewer
    from armrobot.api import cosimulate_ssp

    report = None if args.no_report else viewer.report_path(args.out)
    rows, first, last, recorded = _cosim_warnings(lambda: cosimulate_ssp(
        args.system, args.out, args.stop_time, args.step, args.ordering, args.record, args.retry_smaller,
        args.strict, args.allow_python or (), args.force, progress=True, report=report))
    print(f"wrote {args.out}: {rows} rows ({first:g} to {last:g} s), {recorded} recorded variable(s), {args.ordering}")
    if report is not None:
        print(f"wrote {report} (the replay report: open it in a browser)")
    return 0


def cmd_replay(args) -> int:
    from armrobot.verification.replay import replay

    return replay(args.trials, args.plant, args.controller, args.out, args.force, args.kp, args.kd, args.ordering,
                  args.jobs, args.dask, not args.no_report)


def _output(s, help_text: str) -> None:
    s.add_argument("--out", required=True, type=Path, help=help_text)
    s.add_argument("--force", action="store_true", help="overwrite --out")


def _no_report(s, where: str) -> None:
    s.add_argument("--no-report", action="store_true",
                   help=f"do not write the interactive 3-D replay report ({where}; one HTML file, see armrobot view)")


def _batch_options(s) -> None:
    """--jobs and --dask of the batch commands (verify, sweep, replay)."""
    s.add_argument("--jobs", type=int, default=1, help="parallel local processes (default 1)")
    s.add_argument("--dask", metavar="ADDRESS", help="run on a Dask cluster instead: 'local' (started on this machine "
                                                    "and closed at the end) or a scheduler's address")


def _cosim_parsers(sub) -> None:
    """The co-simulation commands: build-controller-fmu, system, cosim, replay."""
    from armrobot.controllers.assist import KD as ASSIST_KD
    from armrobot.controllers.pd import KD, KP

    s = sub.add_parser("build-controller-fmu", help="build a controller FMU (C, FMI 2.0 / 3.0 co-simulation)")
    s.add_argument("kind", choices=("pd", "torque-replay", "passive", "share", "assist-as-needed"))
    s.add_argument("--fmi", type=int, choices=(2, 3), default=2)
    _platforms_option(s)
    ref = s.add_argument_group("reference (pd, assist-as-needed)")
    ref.add_argument("--trial", type=Path, help="track a trial's recorded angles and rates")
    ref.add_argument("--feedforward", type=Path, help="pd: torques of `armrobot inverse` (CSV) as feedforward")
    ref.add_argument("--target", type=int, default=1,
                     help="or (default) minimum-jerk reaches to the study's centre-out target 1..6 (default 1)")
    ref.add_argument("--segment", choices=("out", "in", "both"), default="both",
                     help="--target: out to it, back from it, or both (default: out and back)")
    ref.add_argument("--duration", type=float, default=1.0, help="--target: time of each movement (s), default 1")
    ref.add_argument("--side", choices=SIDES, default="right")
    s.add_argument("--kp", type=float, default=KP, help=f"pd: position gain (N·m/rad), default {KP:g}")
    s.add_argument("--kd", type=float, help=f"pd, assist-as-needed: rate gain (N·m·s/rad), default {KD:g} "
                   f"(assist-as-needed: {ASSIST_KD:g})")
    s.add_argument("--lam", type=float, default=20.0, help="assist-as-needed: lambda of s = de/dt + lambda e (1/s)")
    s.add_argument("--gain", type=float, default=20.0, help="assist-as-needed: adaptation gain (N·m/rad)")
    s.add_argument("--forgetting", type=float, default=1.0, help="assist-as-needed: forgetting time constant (s)")
    s.add_argument("--grid", type=int, default=4, help="assist-as-needed: RBF centres per motor angle")
    s.add_argument("--torques", type=Path, help="torque-replay, share: CSV of `armrobot inverse` or the chain")
    s.add_argument("--share", type=float, default=0.5, help="share: factor on the arm torques, default 0.5")
    s.add_argument("--delay", type=float, default=0.0,
                   help="torque-replay, share: play the table this much later (s); half the plant's step holds "
                        "each step's mean when the torques step before the plant")
    s.add_argument("--outputs", help="torque-replay, share: the table's columns to play (default: every …tau "
                   "column); passive: its outputs (default robot.motor1.tau,robot.motor2.tau); comma list")
    _output(s, "the .fmu file")
    s.set_defaults(func=cmd_build_controller_fmu)

    s = sub.add_parser("system", help="write an SSP system of FMUs and Python controllers, wired by name")
    s.add_argument("--fmu", action="append", type=Path, help="an FMU component (named after its file)")
    s.add_argument("--python", action="append", nargs="+", metavar="ARG",
                   help="a Python controller: module:Class [key=value ...]")
    s.add_argument("--set", action="append", metavar="COMPONENT.VARIABLE=VALUE",
                   help="a parameter value, e.g. plant.robot.shoulder.phi_start=0.2")
    s.add_argument("--stop-time", type=float, help="default experiment: stop time (s)")
    s.add_argument("--step", type=float, help="default experiment: master step (s)")
    s.add_argument("--ssp-version", choices=("1.0", "2.0"), default="1.0",
                   help="SSP version of the file (default 1.0, read by the most tools)")
    _output(s, "the .ssp file")
    s.set_defaults(func=cmd_system)

    s = sub.add_parser("cosim", help="co-simulate an SSP system with armrobot's fixed-step master; CSV out")
    s.add_argument("system", type=Path, help="the .ssp file")
    s.add_argument("--stop-time", type=float, help="stop time (s), default the system's")
    s.add_argument("--step", type=float, help="master step (s), default the system's")
    s.add_argument("--ordering", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    s.add_argument("--record", nargs="+", metavar="NAME", help="<component>.<variable> to record (default: every output)")
    s.add_argument("--retry-smaller", action="store_true", help="roll back a refused step and retry it in halves")
    s.add_argument("--strict", action="store_true", help="make every warning (e.g. an unconnected input) an error")
    s.add_argument("--allow-python", action="append", metavar="MODULE",
                   help="a module whose Python components the SSP may use (repeat for several); "
                        "none otherwise: an SSP file alone never runs code")
    _output(s, "the CSV file")
    _no_report(s, "beside the CSV: the same name with .html")
    s.set_defaults(func=cmd_cosim)

    s = sub.add_parser("replay", help="replay trials through a plant FMU and a controller; tracking, torques, forces")
    s.add_argument("trials", nargs="+", type=Path, help="trial files or folders")
    s.add_argument("--plant", required=True, type=Path, help="the plant FMU (armrobot build-fmu)")
    s.add_argument("--controller", required=True, help="a kind (pd, assist-as-needed), a controller .fmu or module:Class")
    s.add_argument("--kp", type=float, default=KP, help=f"gain of a controller built per trial (N·m/rad), default {KP:g}")
    s.add_argument("--kd", type=float, default=KD,
                   help=f"rate gain of a controller built per trial (N·m·s/rad), default {KD:g}")
    s.add_argument("--ordering", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    _batch_options(s)
    s.add_argument("--out", type=Path, default=Path("out/replay"), help="folder for trials.csv, summary.json, figures")
    s.add_argument("--force", action="store_true", help="overwrite the results of an earlier replay in --out")
    _no_report(s, "report.html in --out")
    s.set_defaults(func=cmd_replay)


def _version() -> str:
    """``armrobot X.Y.Z`` and the Python it runs on (what a bug report needs first)."""
    import platform

    import armrobot

    return f"armrobot {armrobot.__version__} (Python {platform.python_version()})"


class _Parser(argparse.ArgumentParser):
    """argparse's parser whose errors are one line, as every other error of the command is."""

    def error(self, message: str):
        self.exit(2, f"armrobot: error: {self.prog}: {message} (`{self.prog} --help` lists the options)\n")


def parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    p = _Parser(prog="armrobot", description=USER_HELP, epilog=USER_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")

    def model_args(s, positional: bool = False, required: bool = True):
        if positional:
            s.add_argument("model", nargs="?", help="bundled model name or description .json")
        else:
            s.add_argument("--model", required=required, help="bundled model name or description .json")
        s.add_argument("--side", choices=SIDES, default="right")
        s.add_argument("--params", type=Path, help="robot parameters (JSON), all or some: the others keep their "
                                                   "bundled values (`armrobot params MODEL` writes the full set)")
        arm = s.add_argument_group("subject (models with an arm, e.g. kinarm-exo+arm)")
        arm.add_argument("--sex", choices=("male", "female"))  # no defaults here: Subject's are the model's
        arm.add_argument("--height", type=float, help="stature (m), default 1.82")
        arm.add_argument("--mass", type=float, help="body mass (kg), default 82")
        for seg in ("upper-arm", "forearm", "hand"):
            arm.add_argument(f"--{seg}", type=float, help=f"measured {seg} length (m), replaces the scaled one")
        arm.add_argument("--passive-moments", action="store_true", help="add passive joint moments to the arm")

    def plant_choice(s):
        s.add_argument("--plant", choices=("reduced", "full"),
                       help="reduced: the exact reduced plant (refused if its equivalence check fails); full: the "
                            "closed-chain Exudyn plant; default: reduced wherever its check passes, else full")

    def smoothing(s):
        s.add_argument("--cutoff", type=float, default=20.0,
                       help="smoothing-spline half-gain cut-off (Hz) for differentiating angles (default 20)")
        s.add_argument("--convention", choices=("kinarm", "study"), default="kinarm",
                       help="motor angle and torque columns in Kinarm's convention or the study's Eq. 3-4")

    s = sub.add_parser("dof", help="DOF audit: Grübler, numerical DOF, redundant constraints, rule violations")
    model_args(s, positional=True)
    s.add_argument("--all", action="store_true", help="every bundled model, both sides")
    s.set_defaults(func=cmd_dof)

    s = sub.add_parser("inverse", help="motor torques needed for a recorded reach (mixed dynamics)")
    model_args(s)
    smoothing(s)
    s.add_argument("--trial", required=True, type=Path,
                   help="trial file (.csv, .c3d, .mot, .sto, read as verify reads it) with {Side}_L1Ang, {Side}_L2Ang")
    plant_choice(s)
    _output(s, "CSV: time, motor1_torque, motor2_torque, shoulder_torque, elbow_torque (N·m)")
    s.set_defaults(func=cmd_inverse)

    s = sub.add_parser("forward", help="motion under motor torques (forward dynamics)")
    model_args(s)
    smoothing(s)
    s.add_argument("--torques", required=True, type=Path, help="CSV with time, motor1_torque, motor2_torque (N·m)")
    s.add_argument("--trial", type=Path, help="start from this trial's first sample (else the neutral pose at rest)")
    plant_choice(s)
    _output(s, "CSV: time, {Side}_L1Ang, {Side}_L2Ang, shoulder_angle, elbow_angle (rad)")
    s.set_defaults(func=cmd_forward)

    s = sub.add_parser("roundtrip", help="inverse -> forward on a generated reach; prints the angle RMSE")
    model_args(s, required=False)
    s.add_argument("--all", action="store_true", help="every bundled robot model")
    s.add_argument("--cutoff", type=float, default=20.0)
    s.add_argument("--tolerance", type=float, default=1e-3, help="RMSE (deg) above which the exit status is 1")
    plant_choice(s)
    s.set_defaults(func=cmd_roundtrip)

    s = sub.add_parser("verify", help="replay trials through the study's chains; Tables 4 and 5, figures")
    s.add_argument("paths", nargs="*", help="trial files or folders (.c3d, .csv, .mot, .sto); default: the bundled set")
    s.add_argument("--conditions", default="1,2,3,4", help="conditions to run, e.g. 1,2")
    s.add_argument("--as-condition", type=int, choices=(1, 2, 3, 4), help="condition of files that do not say it")
    s.add_argument("--model", default="kinarm-exo", help="robot for files without robot parameters")
    s.add_argument("--robot", default="own", metavar="own|MODEL",
                   help="own: a file's own robot parameters (4-link), else --model; MODEL: that bundled robot "
                        "for every file (e.g. kinarm-exo, the study's 12-link)")
    s.add_argument("--side", choices=SIDES, help="side to evaluate in files that hold both (default: inferred)")
    _batch_options(s)
    s.add_argument("--out", default="out/verify", help="folder for trials.csv, summary.json and figures")
    s.add_argument("--force", action="store_true", help="overwrite the results of an earlier run in --out")
    s.add_argument("--via-fmu", action="store_true",
                   help="run each chain's forward step as a co-simulation of the plant FMU and a torque FMU")
    _no_report(s, "report.html in --out")
    plant_choice(s)
    s.set_defaults(func=cmd_verify)

    s = sub.add_parser("sweep", help="the verification pipeline over a grid of parameter sets; one table")
    s.add_argument("spec", type=Path, help='sweep file (JSON): {"trials": [...], "conditions": [...], "grid": '
                                           '{"robot.L1": [...], "subject.height": [...], '
                                           '"friction.motor1.viscous": [...]}} (docs: verification, Parameter sweeps)')
    _batch_options(s)
    s.add_argument("--out", default="out/sweep", help="folder for sweep.csv")
    s.add_argument("--force", action="store_true", help="overwrite an earlier sweep.csv in --out")
    s.set_defaults(func=cmd_sweep)

    s = sub.add_parser("params", help="write a robot's parameter set (units, ranges, descriptions) for --params")
    s.add_argument("model", help="bundled robot or ROBOT+arm model, e.g. kinarm-exo")
    s.add_argument("--out", type=Path, help="the .json file to write (default: print it)")
    s.add_argument("--force", action="store_true", help="overwrite --out")
    s.set_defaults(func=cmd_params)

    s = sub.add_parser("build-fmu", help="build an FMI 2.0 / 3.0 co-simulation FMU of a robot (with the arm)")
    model_args(s)
    s.add_argument("--arm", choices=("none", "passive", "active"),
                   help="the subject's arm: none (default for a robot), passive (relaxed, with passive joint "
                        "moments; ROBOT+arm) or active (arm torque inputs); a description file decides it itself")
    s.add_argument("--fmi", type=int, choices=(2, 3), default=2)
    plant_choice(s)
    _platforms_option(s)
    s.add_argument("--runtime", choices=("c", "python"),
                   help="c: a standalone FMU in plain C, which needs nothing on the importing machine (the default "
                        "wherever the reduced plant's check passes); python: hosted by armrobot's Python (the full "
                        "plant, --plant full, always is), which needs a Python with armrobot's dependencies (exudyn, "
                        "numpy, scipy, jsonschema) on the importing machine, Linux x86-64 only")
    _output(s, "the .fmu file")
    s.set_defaults(func=cmd_build_fmu)

    s = sub.add_parser("generate-data", help="rebuild the bundled synthetic data set (bit for bit)")
    s.add_argument("--out", help="folder (default: the bundled data folder of the package)")
    s.add_argument("--force", action="store_true", help="overwrite existing trial files")
    s.set_defaults(func=cmd_generate_data)

    s = sub.add_parser("export-modelica", help="write a model as a Modelica package (MSL 4.0.0 MultiBody)")
    model_args(s, positional=True)
    _output(s, "the package folder to write (package.mo, Plant.mo, ...)")
    s.add_argument("--flat", action="store_true",
                   help="instead: the exact reduced plant as one flat Modelica model (built-in types only) in --out")
    s.set_defaults(func=cmd_export_modelica)

    s = sub.add_parser("export-osim", help="write a model as an OpenSim 4 model (.osim)")
    model_args(s, positional=True)
    _output(s, "the .osim file")
    s.set_defaults(func=cmd_export_osim)

    s = sub.add_parser("import-osim", help="read an OpenSim 4 model (.osim) into a description (.json)")
    s.add_argument("osim", type=Path, help="the .osim file")
    model_args(s, required=False)  # --model: the model the file was exported from, for its outputs and channels
    _output(s, "the description .json to write")
    s.set_defaults(func=cmd_import_osim)

    for name, help_text, func in (("draw", "labelled top view of a model's linkage (PNG)", cmd_draw),
                                  ("describe", "write a model's description as JSON", cmd_describe)):
        s = sub.add_parser(name, help=help_text)
        model_args(s, positional=True)
        _output(s, "the file to write")
        s.set_defaults(func=func)
    s = sub.add_parser("view", help="interactive 3-D replay report of a model, a trial or a run (one HTML file)")
    model_args(s, positional=True)
    s.add_argument("--trial", type=Path, help="a trial (.c3d, .csv, .mot, .sto): animate it, with the model's "
                                               "inverse -> forward round trip beside the recording")
    s.add_argument("--run", type=Path, help="a run's CSV (forward, inverse or cosim): animate it; with --trial, "
                                             "compared with that recording")
    s.add_argument("--cutoff", type=float, default=20.0, help="--trial: smoothing-spline cut-off (Hz), default 20")
    _output(s, "the .html report")
    s.set_defaults(func=cmd_view)
    _cosim_parsers(sub)
    return p


_show_warning = warnings.showwarning


def _warn(message, category, filename, lineno, file=None, line=None) -> None:
    """An ArmrobotWarning as one line (others as Python prints them)."""
    from armrobot.errors import ArmrobotWarning

    if issubclass(category, ArmrobotWarning):
        print(f"armrobot: warning: {message}", file=sys.stderr)
    else:
        _show_warning(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script."""
    args = parser().parse_args(argv)
    warnings.showwarning = _warn
    try:
        cutoff = getattr(args, "cutoff", 1.0)
        if not (np.isfinite(cutoff) and cutoff > 0):
            raise ArmrobotError(f"--cutoff: the smoothing cut-off must be a positive number of Hz, got {cutoff!r}")
        return args.func(args)
    except ArmrobotError as e:
        print(f"armrobot: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # the machine's (a full disk, a quota, permissions) where no writer names its file itself
        print(f"armrobot: error: {e.filename or 'armrobot'}: {e.strerror or e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

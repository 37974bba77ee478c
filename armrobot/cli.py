"""The `armrobot` command: argument parsing, printing and exit codes only.

Exit status: 0 success, 1 an audit or check that failed, 2 bad input (the
one-line message names the file, field, channel, sample or constraint).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from armrobot.errors import ArmrobotError, AssemblyError

SIDES = ("right", "left")


def _subject(args):
    from armrobot.models.arms.anthropometry import Subject

    lengths = tuple((k, v) for k, v in (("upper_arm", args.upper_arm), ("forearm", args.forearm),
                                        ("hand", args.hand)) if v is not None)
    return Subject(args.sex, args.height, args.mass, lengths)


def _model(args, name: str | None = None, side: str | None = None):
    from armrobot.models import model

    return model(name or args.model, side or args.side, args.params, _subject(args), args.passive_moments)


def _plant(desc):
    from armrobot.plant.system import Plant

    return Plant(desc)


def _angles(trial, convention: str):
    """(angles, rates, accelerations) keyed by output name, in Kinarm's convention (rad)."""
    from armrobot.data.conventions import angles_to_kinarm

    def pair(kind: str, required: bool):
        if not required and not (trial.has(f"L1{kind}") and trial.has(f"L2{kind}")):
            return None
        return angles_to_kinarm({"L1Ang": trial.side_channel(f"L1{kind}"),
                                 "L2Ang": trial.side_channel(f"L2{kind}")}, convention)

    angles = pair("Ang", True)
    rates, accelerations = pair("Vel", False), pair("Acc", False)
    return angles, rates, accelerations


def cmd_dof(args) -> int:
    from armrobot.models import library
    from armrobot.plant.audit import audit

    if args.all:
        targets = [(n, s) for n in library.names() for s in SIDES]
    elif args.model:
        targets = [(args.model, args.side)]
    else:
        raise ArmrobotError("dof: give a MODEL or --all")
    ok = True
    for name, side in targets:
        result = audit(_model(args, name, side))
        print("\n".join(result.lines()))
        print()
        if result.assembly_error:
            raise AssemblyError(result.assembly_error)
        ok &= result.consistent
    return 0 if ok else 1


def cmd_inverse(args) -> int:
    from armrobot.data import csvfile
    from armrobot.data.conventions import torques_from_kinarm
    from armrobot.plant.replay import coupled_outputs, motor_torques

    desc = _model(args)
    trial = csvfile.read(args.trial, args.side)
    angles, rates, accelerations = _angles(trial, args.convention)
    plant = _plant(desc)
    result, torques = motor_torques(plant, trial.time, angles, rates if accelerations else None,
                                    accelerations if rates else None, args.cutoff)
    recorded = torques_from_kinarm({k: torques[k] for k in ("motor1", "motor2")}, args.convention)
    columns = {"time": trial.time}
    columns.update({f"{name}_torque": value for name, value in recorded.items()})
    columns.update({k: v for k, v in torques.items() if k.endswith("_torque")})
    if any(c.name.startswith("arm.") for c in desc.coordinates):
        columns.update(coupled_outputs(plant, result))  # arm angles, speeds, torques; hand interaction
    csvfile.write(args.out, columns, args.force)
    print(f"wrote {args.out}: {trial.time.size} samples, columns {', '.join(columns)}")
    return 0


def cmd_forward(args) -> int:
    from armrobot.data import csvfile
    from armrobot.data.conventions import angles_from_kinarm, torques_to_kinarm
    from armrobot.data.trial import channel
    from armrobot.plant.replay import initial_state, motion_from_torques, trial_start

    desc = _model(args)
    plant = _plant(desc)
    table = csvfile.read(args.torques, args.side)
    torques = torques_to_kinarm({k: table.get(f"{k}_torque") for k in ("motor1", "motor2")}, args.convention)
    if args.trial:
        trial = csvfile.read(args.trial, args.side)
        angles, rates, _ = _angles(trial, args.convention)
        start = initial_state(plant, *trial_start(trial.time, angles, rates, args.cutoff))
    else:
        start = initial_state(plant)
    _, outputs = motion_from_torques(plant, table.time, torques, start)
    recorded = angles_from_kinarm({k: outputs[k] for k in ("L1Ang", "L2Ang")}, args.convention)
    columns = {"time": table.time, channel(args.side, "L1Ang"): recorded["L1Ang"],
               channel(args.side, "L2Ang"): recorded["L2Ang"],
               "shoulder_angle": outputs["shoulder_angle"], "elbow_angle": outputs["elbow_angle"]}
    csvfile.write(args.out, columns, args.force)
    print(f"wrote {args.out}: {table.time.size} samples")
    return 0


def cmd_roundtrip(args) -> int:
    """Inverse -> forward on a generated 1 s minimum-jerk reach; prints the angle error."""
    from armrobot.data.reach import kinarm_reach
    from armrobot.data.trial import channel
    from armrobot.models import library
    from armrobot.plant.replay import initial_state, motion_from_torques, motor_torques, trial_start

    targets = [(n, args.side) for n in library.names()] if args.all or not args.model else [(args.model, args.side)]
    targets = [(n, s) for n, s in targets if n != "arm"]
    worst = 0.0
    for name, side in targets:
        desc = _model(args, name, side)
        plant = _plant(desc)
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
        print(f"{name} ({side}): 1 s minimum-jerk reach at 1 kHz, inverse {t1 - t0:.2f} s, forward {t2 - t1:.2f} s; "
              f"RMSE L1Ang {errs['L1Ang']:.2e} deg, L2Ang {errs['L2Ang']:.2e} deg; "
              f"peak |T1| {np.abs(torques['motor1']).max():.3f} N·m, |T2| {np.abs(torques['motor2']).max():.3f} N·m")
    return 0 if worst <= args.tolerance else 1


def cmd_draw(args) -> int:
    from armrobot.models.drawing import draw
    from armrobot.plant.assembly import Assembler

    desc = _model(args)
    plant = _plant(desc)
    assembler = Assembler(plant, desc.independent_coordinates)
    q, _ = assembler.positions(plant.default_coordinates()[assembler.prescribed])
    draw(desc, dict(zip(plant.names, q)), args.out, args.force)
    print(f"wrote {args.out}")
    return 0


def cmd_describe(args) -> int:
    from armrobot.models import save

    save(_model(args), args.out, args.force)
    print(f"wrote {args.out}")
    return 0


def parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    p = argparse.ArgumentParser(prog="armrobot", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def model_args(s, positional: bool = False, required: bool = True):
        if positional:
            s.add_argument("model", nargs="?", help="bundled model name or description .json")
        else:
            s.add_argument("--model", required=required, help="bundled model name or description .json")
        s.add_argument("--side", choices=SIDES, default="right")
        s.add_argument("--params", type=Path, help="parameter set (JSON) replacing the bundled one")
        arm = s.add_argument_group("subject (models with an arm, e.g. kinarm-exo+arm)")
        arm.add_argument("--sex", choices=("male", "female"), default="male")
        arm.add_argument("--height", type=float, default=1.82, help="stature (m), default 1.82")
        arm.add_argument("--mass", type=float, default=82.0, help="body mass (kg), default 82")
        for seg in ("upper-arm", "forearm", "hand"):
            arm.add_argument(f"--{seg}", type=float, help=f"measured {seg} length (m), replaces the scaled one")
        arm.add_argument("--passive-moments", action="store_true", help="add passive joint moments to the arm")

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
    s.add_argument("--trial", required=True, type=Path, help="CSV with time, {Side}_L1Ang, {Side}_L2Ang (rad)")
    s.add_argument("--out", required=True, type=Path)
    s.add_argument("--force", action="store_true", help="overwrite --out")
    s.set_defaults(func=cmd_inverse)

    s = sub.add_parser("forward", help="motion under motor torques (forward dynamics)")
    model_args(s)
    smoothing(s)
    s.add_argument("--torques", required=True, type=Path, help="CSV with time, motor1_torque, motor2_torque (N·m)")
    s.add_argument("--trial", type=Path, help="start from this trial's first sample (else the neutral pose at rest)")
    s.add_argument("--out", required=True, type=Path)
    s.add_argument("--force", action="store_true", help="overwrite --out")
    s.set_defaults(func=cmd_forward)

    s = sub.add_parser("roundtrip", help="inverse -> forward on a generated reach; prints the angle RMSE")
    model_args(s, required=False)
    s.add_argument("--all", action="store_true", help="every bundled robot model")
    s.add_argument("--cutoff", type=float, default=20.0)
    s.add_argument("--tolerance", type=float, default=1e-3, help="RMSE (deg) above which the exit status is 1")
    s.set_defaults(func=cmd_roundtrip)

    for name, help_text, func in (("draw", "labelled top view of a model's linkage (PNG)", cmd_draw),
                                  ("describe", "write a model's description as JSON", cmd_describe)):
        s = sub.add_parser(name, help=help_text)
        model_args(s, positional=True)
        s.add_argument("--out", required=True, type=Path)
        s.add_argument("--force", action="store_true", help="overwrite --out")
        s.set_defaults(func=func)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script."""
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except ArmrobotError as e:
        print(f"armrobot: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""Runs to replay, built from what armrobot's commands have: a trial, a run's CSV, a
verification's or a replay's trial results, a co-simulation's CSV.

Every run's plots are the same few panels (:func:`robot_panels`): robot joint angles
(shoulder, elbow; deg), recorded against simulated, and their residual; robot joint torques
(Kinarm's TSHO = T1 − T2, TELB = T2; N·m), recorded CMD + FRC against simulated, and their
residual; with the arm, the hand–hand-rest interaction force (N, ground axes) and the arm's
joint angles. Only the panels a source has data for are drawn.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from armrobot.data import csvfile
from armrobot.data.conventions import joint_angles, joint_torques
from armrobot.data.files import read_trial
from armrobot.data.trial import Trial, recorded_angles
from armrobot.errors import ArmrobotError, TrialError
from armrobot.models.description import ModelDescription, from_dict
from armrobot.models.mirror import mirror
from armrobot.plant import channels
from armrobot.plant.motion import DEFAULT_CUTOFF_HZ

from .page import Panel, Run, comparison, components
from .scene import TO_DISPLAY

JOINTS = ("shoulder", "elbow")
Series = dict[str, np.ndarray]


def joint_degrees(angles: Series | None, side: str) -> Series | None:
    """Kinarm's shoulder and elbow angles (deg) of robot angles keyed L1Ang, L2Ang (rad)."""
    return None if not angles else dict(zip(JOINTS, (np.degrees(x) for x in
                                                      joint_angles(angles["L1Ang"], angles["L2Ang"], side))))


def joint_torque(torques: Series | None, side: str) -> Series | None:
    """Kinarm's joint torques TSHO = T1 − T2, TELB = T2 (N·m) of motor torques keyed motor1, motor2."""
    return None if not torques else dict(zip(JOINTS, joint_torques(torques["motor1"], torques["motor2"], side)))


def in_display_axes(vector: Series) -> Series:
    """A vector's ground components {x, y, z} (y up) in the 3-D view's axes: x right, y forward, z up."""
    ground = np.array([vector["x"], vector["y"], vector["z"]])
    shown = TO_DISPLAY @ ground.reshape(3, -1)
    return {name: shown[k].reshape(np.shape(vector["x"])) for k, name in enumerate(("x right", "y forward", "z up"))}


def robot_panels(time: np.ndarray, angles: tuple[Series | None, Series | None] = (None, None),
                 torques: tuple[Series | None, Series | None] = (None, None), simulated_time: np.ndarray | None = None,
                 torque_time: np.ndarray | None = None, force: tuple[np.ndarray, Series] | None = None,
                 arm: tuple[np.ndarray, Series] | None = None) -> list[Panel]:
    """The panels of a run. `angles` (recorded, simulated) robot joint angles keyed shoulder,
    elbow (deg; the recorded at `time`, the simulated at `simulated_time`, default `time`);
    `torques` (recorded, simulated) robot joint torques keyed shoulder, elbow (N·m; the
    simulated at `torque_time`, default `simulated_time`); `force` (times, {x, y, z}) the
    interaction force on the hand (N, ground axes; shown in the 3-D view's); `arm` (times, {coordinate: rad}) the arm's joint angles."""
    sim_time = time if simulated_time is None else simulated_time
    tau_time = sim_time if torque_time is None else torque_time
    out = []
    rec, sim = angles
    if rec or sim:
        out += comparison("robot joint angles", "deg", time if rec else sim_time, rec, sim, sim_time)
    rec, sim = torques
    if rec or sim:
        out += comparison("robot joint torques (TSHO, TELB)", "N·m", time if rec else tau_time, rec, sim, tau_time)
    if force is not None:
        out.append(components("interaction force on the hand", "N", force[0], in_display_axes(force[1])))
    if arm is not None and arm[1]:
        out.append(components("arm joint angles", "deg", arm[0], {k: np.degrees(v) for k, v in arm[1].items()},
                              magnitude=False))
    return out


def _recorded_torques(trial: Trial) -> Series | None:
    """The trial's applied motor torques CMD + FRC (as Kinarm's analysis software adds them), if it has them."""
    if not all(trial.has(f"M{k}Tor{x}") for k in (1, 2) for x in ("CMD", "FRC")):
        return None
    return {f"motor{k}": trial.side_channel(f"M{k}TorCMD") + trial.side_channel(f"M{k}TorFRC") for k in (1, 2)}


def _has_arm(desc: ModelDescription) -> bool:
    return bool(channels.robot_prefix(desc))


def trial_run(desc: ModelDescription, path: str | Path, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> Run:
    """A trial on `desc`, with the model's round trip beside the recording: the torques of its
    inverse dynamics (mixed dynamics of the recorded angles, as ``armrobot inverse``), then the
    angles of its forward dynamics under them from the trial's first sample (as ``armrobot
    forward --trial``); with the arm, the interaction force and the arm's angles of the inverse step."""
    from armrobot.plant.reduced_plant import use  # the engine here: the other runs were simulated elsewhere
    from armrobot.plant.replay import coupled_outputs, initial_state, motion_from_torques, motor_torques, trial_start
    from armrobot.plant.system import Plant

    trial = read_trial(path, desc.side)  # the model's side: a trial of the other side is refused by name
    plant = Plant(desc)
    which = use(plant)
    angles, rates, accelerations = recorded_angles(trial)
    result, torques = motor_torques(plant, trial.time, angles, rates, accelerations, cutoff_hz)
    start = initial_state(plant, *trial_start(trial.time, angles, rates, cutoff_hz))
    _, simulated = motion_from_torques(plant, trial.time, {m: torques[m] for m in ("motor1", "motor2")}, start)
    force = arm = None
    if _has_arm(desc):
        outputs = coupled_outputs(plant, result)
        force = (trial.time, {a: outputs[f"interaction.force.{a}"] for a in "xyz"})
        arm = (trial.time, {n[len("arm."):]: outputs[n] for n in outputs if n.startswith("arm.") and n.count(".") == 1})
    panels = robot_panels(trial.time, (joint_degrees(angles, trial.side), joint_degrees(simulated, trial.side)),
                          (joint_torque(_recorded_torques(trial), trial.side), joint_torque(torques, trial.side)),
                          force=force, arm=arm)
    notes = [f"{Path(path).name}: recorded angles and CMD + FRC torques",
             "simulated: the model's inverse dynamics of the recorded angles (torques), then its forward dynamics "
             "under those torques from the first sample (angles)", which.partition(": ")[2]]
    return Run(Path(path).name, desc, trial.time, (angles["L1Ang"], angles["L2Ang"]), panels,
               group=_group_of(trial), notes=notes, recorded=(trial.time, angles["L1Ang"], angles["L2Ang"]),
               shows="recorded")


def _group_of(trial: Trial) -> str:
    return f"condition {trial.condition}" if trial.condition else "trial"


def _column(table: Trial, endings: tuple[str, ...], within: str | None = None) -> np.ndarray | None:
    """The column whose name is, or ends with '.' + , the first of `endings` that one column has.
    `within` (a component's name): that component's columns (``within.…``) first, then the others'.
    Several columns of the same rank (two plants' outputs) are refused: which one is meant is unclear."""
    for ending in endings:
        found = [n for n in table.channels if n == ending or n.endswith("." + ending)]
        if within is not None:
            inside = [n for n in found if n.startswith(within + ".")]
            found = inside or found
        if len(found) == 1:
            return table.get(found[0])
        if len(found) > 1:
            raise TrialError(f"{table.source}: several columns end with {ending!r}: {', '.join(found)}; "
                             "which one to show?")
    return None


def _run_columns(table: Trial, side: str, plant: str | None = None
                 ) -> tuple[Series | None, Series | None, tuple | None, tuple | None]:
    """(robot angles, motor torques, interaction force, arm angles) a run's CSV holds, by the
    names armrobot writes: ``{Side}_L1Ang`` (forward), ``…robot.motor1.phi`` (a plant FMU's
    outputs), ``motor1_torque`` (inverse), ``…robot.motor1.tau`` (a controller's outputs),
    ``…interaction.force.x`` and ``…arm.<coordinate>[.phi]``; `plant` names the plant component
    of a co-simulation, whose outputs are taken first (and the other components' torques)."""
    from armrobot.data.trial import channel

    def pair(first: tuple, second: tuple, keys: tuple[str, str], within) -> Series | None:
        a, b = _column(table, first, within), _column(table, second, within)
        return dict(zip(keys, (a, b))) if a is not None and b is not None else None

    controller = None if plant is None else next((n.partition(".")[0] for n in table.channels
                                                  if n.endswith("robot.motor1.tau") and not n.startswith(plant + ".")),
                                                 None)
    angles = pair((channel(side, "L1Ang"), "L1Ang", "robot.motor1.phi"), (channel(side, "L2Ang"), "L2Ang",
                                                                           "robot.motor2.phi"), ("L1Ang", "L2Ang"), plant)
    torques = pair(("motor1_torque", "robot.motor1.tau"), ("motor2_torque", "robot.motor2.tau"), ("motor1", "motor2"),
                   controller)
    parts = {a: _column(table, (f"interaction.force.{a}",), plant) for a in "xyz"}
    force = (table.time, parts) if all(v is not None for v in parts.values()) else None
    arm = {}
    for name in table.channels:
        head, _, rest = name.partition("arm.")
        coordinate = rest.removesuffix(".phi")
        if rest and (head == "" or head == f"{plant}.") and "." not in coordinate:
            arm[coordinate] = table.get(name)
    return angles, torques, force, ((table.time, arm) if arm else None)


def csv_run(desc: ModelDescription | None, path: str | Path, trial: str | Path | None = None,
            plant: str | None = None, side: str | None = None) -> Run:
    """A run's CSV on `desc` (``armrobot forward``'s, ``inverse``'s or ``cosim``'s), beside the
    recording `trial` when given: its robot angles animate the model (else the trial's; else the
    model stands at its neutral pose) and its torques, force and arm angles are plotted. `plant`:
    the plant component of a co-simulation (:func:`_run_columns`); `side` that of the run (default
    the model's; `desc` is mirrored to it); `desc` None: the plots alone."""
    side = side or (desc.side if desc is not None else "right")
    if desc is not None and desc.side != side:
        desc = mirror(desc)
    table = csvfile.read(path, side, numeric_only=True)  # a co-simulation may record strings too
    angles, torques, force, arm = _run_columns(table, side, plant)
    recording = rec_angles = rec_torques = None
    if trial is not None:
        recording = read_trial(trial, side)
        rec_angles, _, _ = recorded_angles(recording)
        rec_torques = _recorded_torques(recording)
    if (angles is None and torques is None and force is None and not arm and recording is None and plant is None
            and not table.channels):
        raise TrialError(f"{path}: no column to show: expected robot angles ({{Side}}_L1Ang, …robot.motor1.phi), "
                         "motor torques (motor1_torque, …robot.motor1.tau), …interaction.force.x or any number")
    time = recording.time if recording is not None else table.time
    panels = robot_panels(time, (joint_degrees(rec_angles, side), joint_degrees(angles, side)),
                          (joint_torque(rec_torques, side), joint_torque(torques, side)), table.time, force=force,
                          arm=arm)
    if not panels:  # a co-simulation without armrobot's names: every recorded variable, by component
        by_component: dict[str, dict] = {}
        for name in table.channels:
            component, _, variable = name.partition(".")
            by_component.setdefault(component, {})[variable or name] = table.get(name)
        panels = [components(f"{c}: recorded variables", "", table.time, v, magnitude=False)
                  for c, v in by_component.items()]
    shown, shows = (angles, "simulated") if angles is not None else (rec_angles, "recorded")
    notes = [f"{Path(path).name}: the run" + (f"; {Path(trial).name}: the recording" if trial else "")]
    if shown is None:
        notes.append("no robot angles in the run: the model at its neutral pose")
    return Run(Path(path).name, desc, table.time if angles is not None else time,
               None if shown is None else (shown["L1Ang"], shown["L2Ang"]), panels, group="run", notes=notes,
               recorded=None if rec_angles is None else (recording.time, rec_angles["L1Ang"], rec_angles["L2Ang"]),
               shows=shows)


def model_run(desc: ModelDescription) -> Run:
    """The model alone, at its neutral pose."""
    return Run(desc.name, desc, np.zeros(1), None, [], group="model", notes=["the model at its neutral pose"],
               shows="recorded")


# -- the batch commands' results ----------------------------------------------------------
def _label(result) -> str:
    series = result.series
    what = ", ".join(x for x in (series.get("segment") and f"{series['segment']}",
                                 series.get("target") and f"target {series['target']}") if x)
    return f"{Path(result.file).name}" + (f" ({what})" if what else "")


def _pairs(series: dict[str, tuple]) -> tuple[Series, Series]:
    """{joint: (recorded, simulated)} -> ({joint: recorded}, {joint: simulated})."""
    return {j: v[0] for j, v in series.items()}, {j: v[1] for j, v in series.items()}


def verification_run(result) -> Run:
    """A verify trial result (:class:`armrobot.verification.verification.TrialResult`) as a run:
    the chain's final forward simulation animates the model (the description the chain simulated
    travels in ``series["model"]``, the robot angles in ``series["robot"]``), recorded against
    simulated joint angles and, for the validation conditions, torques; with the arm, the
    interaction force of the chain's mixed dynamics (``series["force"]``)."""
    s = result.series
    recorded, simulated = s["robot"]["recorded"], s["robot"]["simulated"]
    torques = _pairs(s["torque"]) if s.get("torque") else (None, None)
    force = (s["time"], s["force"]) if s.get("force") else None
    panels = robot_panels(s["time"], _pairs(s["angle"]), torques, force=force)
    notes = [f"condition {result.condition}: the chain's final forward simulation against the recorded angles"
             + ("; its mixed-dynamics robot torques against the recorded CMD + FRC" if s.get("torque") else "")
             + ("; the interaction force of its mixed dynamics" if force else "")]
    return Run(_label(result), s["model"], s["time"], (simulated["L1Ang"], simulated["L2Ang"]), panels,
               group=f"condition {result.condition}", notes=notes,
               recorded=(s["time"], recorded["L1Ang"], recorded["L2Ang"]))


def replay_run(result, desc: ModelDescription) -> Run:
    """A replay trial result (:func:`armrobot.verification.replay.replay_trial`) on the plant FMU's
    description `desc`, mirrored for a trial of the other side (``series["side"]``) as the FMU then
    builds it; the co-simulated robot angles (``series["robot"]``) animate it."""
    s = result.series
    recorded, simulated = s["robot"]["recorded"], s["robot"]["simulated"]
    side = s.get("side", desc.side)
    if side != desc.side:
        desc = mirror(desc)
    played = {n.removeprefix("robot."): v for n, (_, v) in s.get("torque", {}).items()}
    applied = {n.removeprefix("robot."): v for n, (_, v) in (s.get("recorded_torque") or {}).items()}
    motors = ("motor1", "motor2")
    torque_time = next(iter(s["torque"].values()))[0] if s.get("torque") else None
    torques = tuple(joint_torque(t, side) if set(motors) <= set(t) else None for t in (applied, played))
    panels = robot_panels(s["time"], _pairs(s["angle"]), torques, torque_time=torque_time, force=s.get("force"))
    return Run(_label(result), desc, s["time"], (simulated["L1Ang"], simulated["L2Ang"]), panels,
               group=f"condition {result.condition}" if result.condition else "trials",
               notes=["co-simulated (plant FMU and controller) against the recorded angles; the controller's "
                      "torques against the recorded CMD + FRC"],
               recorded=(s["time"], recorded["L1Ang"], recorded["L2Ang"]))


def fmu_description(path: str | Path) -> ModelDescription:
    """The description a plant FMU built by armrobot embeds (its resources' description file)."""
    from armrobot.fmu.unit import DESCRIPTION_FILE

    try:
        with zipfile.ZipFile(path) as z:
            text = z.read(f"resources/{DESCRIPTION_FILE}").decode("utf-8")
    except (OSError, KeyError, zipfile.BadZipFile):
        raise ArmrobotError(f"{path}: not a plant FMU of armrobot (no resources/{DESCRIPTION_FILE} inside)") from None
    return replace(from_dict(json.loads(text), f"{Path(path).name}: embedded description"), source="")

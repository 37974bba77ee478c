"""Kinarm-style position control: feedforward plus PD per motor, tracking a reference table.

    tau = feedforward(t) + kp·(phi_ref(t) − phi) + kd·(w_ref(t) − w)      (N·m)

per channel ``robot.motorN`` (``.phi`` rad, ``.w`` rad/s in, ``.tau`` N·m out); the
reference is a :class:`~armrobot.controllers.table.Table` (a trial's recorded angles and
rates, optionally ``armrobot inverse`` torques as feedforward, or a minimum-jerk reach).
The `pd` controller FMU (:mod:`armrobot.fmu.controllers`) computes the same law in C.

Default gains :data:`KP`, :data:`KD` (docs/controller-gains.md): the one set of `build-controller-fmu
pd`, `replay --controller pd` and this class.
"""

from __future__ import annotations

from .table import MOTORS, Table, reference_from_trial
from .tracking import PositionController, Reference

# The pd controller's default gains, everywhere (N·m/rad, N·m·s/rad): a replay of the 24 bundled
# condition-1 trials through the 4-link plant FMU tracks them to 0.04 deg RMSE on average.
KP, KD = 200.0, 5.0


class PD(PositionController):
    """The `pd` controller; `trial` (and `feedforward`) build the reference when none is given."""

    kind = "pd"

    def __init__(self, reference: Table | None = None, kp: float = KP, kd: float = KD,
                 trial: str | None = None, feedforward: str | None = None, step_size: float | None = None,
                 channels: tuple[str, ...] = tuple(f"robot.{m}" for m in MOTORS)):
        if reference is None:
            if trial is None:
                raise TypeError("PD needs a reference table or a trial file (trial=...)")
            reference = reference_from_trial(trial, feedforward)
        self.table, self.channel_names, self.step_size = reference, tuple(channels), step_size
        refs = {c: Reference(reference.times, reference.columns[f"{c}.phi"], reference.columns[f"{c}.w"],
                             reference.columns.get(f"{c}.tau")) for c in self.channel_names}
        super().__init__(refs, float(kp), float(kd))
        self.parameters = {"kp": self.kp, "kd": self.kd}

"""Open-loop torque controllers: zero torque, a replayed torque table, and the study's
condition 4 (the robot's torques plus a share of the arm's).

Each output ``<part>.<joint>.tau`` (N·m) is the table's column of that name, linear
between samples, played `delay` seconds late (default 0); `Share` scales the arm columns
(``arm.…``) by its `share` parameter. A plant that holds its inputs over a step of h and
steps after the torque controller gets each step's mean of the linear table with
``delay = h/2`` — the load an integrator with linear loads sees.
The `passive`, `torque-replay` and `share` controller FMUs compute the same in C.
"""

from __future__ import annotations

from armrobot.errors import ArmrobotError

from .table import MOTORS, Table, torque_table

ROBOT_OUTPUTS = tuple(f"robot.{m}.tau" for m in MOTORS)


class Passive:
    """Zero torque on every output (a robot that only follows the arm)."""

    kind = "passive"
    inputs: tuple[str, ...] = ()

    def __init__(self, outputs: tuple[str, ...] | str = ROBOT_OUTPUTS, step_size: float | None = None):
        self.outputs = tuple(outputs.split(",")) if isinstance(outputs, str) else tuple(outputs)
        self.step_size, self.parameters = step_size, {}

    def reset(self) -> None:
        """Stateless."""

    def step(self, t: float, values: dict[str, float]) -> dict[str, float]:
        """Zero on every output (N·m)."""
        return {n: 0.0 for n in self.outputs}


class TorqueReplay:
    """Plays a torque table: every ``….tau`` column becomes an output (unless `outputs` picks some)."""

    kind = "torque-replay"
    inputs: tuple[str, ...] = ()

    def __init__(self, table: Table | None = None, torques: str | None = None,
                 outputs: tuple[str, ...] | None = None, step_size: float | None = None, delay: float = 0.0):
        if table is None:
            if torques is None:
                raise TypeError(f"{type(self).__name__} needs a torque table or a CSV file (torques=...)")
            table = torque_table(torques)
        self.table, self.step_size = table, step_size
        self.outputs = tuple(outputs) if outputs else tuple(n for n in table.columns if n.endswith(".tau"))
        missing = [n for n in self.outputs if n not in table.columns]
        if missing:
            raise ArmrobotError(f"{table.source}: no torque column {missing[0]!r} for the outputs (it has "
                                f"{', '.join(table.columns)})")
        self.parameters: dict[str, float] = {"delay": float(delay)}

    def gain(self, name: str) -> float:
        """The factor on output `name` (1 here)."""
        return 1.0

    def reset(self) -> None:
        """Stateless."""

    def step(self, t: float, values: dict[str, float]) -> dict[str, float]:
        """The table's torques at `t` − delay (N·m), each times its gain."""
        at = t - self.parameters["delay"]
        return {n: self.gain(n) * self.table.value(n, at) for n in self.outputs}


class Share(TorqueReplay):
    """Condition 4: the robot's torques as recorded plus `share` of the arm torques (arm.… columns)."""

    kind = "share"

    def __init__(self, table: Table | None = None, torques: str | None = None, share: float = 0.5,
                 outputs: tuple[str, ...] | None = None, step_size: float | None = None, delay: float = 0.0):
        super().__init__(table, torques, outputs, step_size, delay)
        self.parameters["share"] = float(share)

    def gain(self, name: str) -> float:
        """`share` on the arm's torques, 1 on the robot's."""
        return self.parameters["share"] if name.startswith("arm.") else 1.0

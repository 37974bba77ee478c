"""Tracking of reference trajectories: feedforward plus PD feedback per channel."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armrobot.errors import ArmrobotError


@dataclass(frozen=True)
class Reference:
    """A sampled reference: times (s), positions (rad), rates (rad/s) and optional feedforward (N·m)."""

    times: np.ndarray
    position: np.ndarray
    rate: np.ndarray
    feedforward: np.ndarray | None = None

    def at(self, t: float) -> tuple[float, float, float]:
        """Position, rate and feedforward at `t`, linearly interpolated (held outside the samples)."""
        ff = 0.0 if self.feedforward is None else float(np.interp(t, self.times, self.feedforward))
        return float(np.interp(t, self.times, self.position)), float(np.interp(t, self.times, self.rate)), ff


class PositionController:
    """u = feedforward + kp·(reference − phi) + kd·(reference rate − w), per channel.

    `channels` maps a variable prefix (e.g. ``robot.motor1``) to its reference; the
    controller reads ``<prefix>.phi`` and ``<prefix>.w`` and writes ``<output>.tau``,
    `outputs` naming the output prefix of each channel (default: the same prefix).
    Gains in N·m/rad and N·m·s/rad.
    """

    def __init__(self, channels: dict[str, Reference], kp: float, kd: float, outputs: dict[str, str] | None = None):
        self.channels = channels
        self.kp, self.kd = float(kp), float(kd)
        self.output_names = outputs or {k: k for k in channels}
        unnamed = [k for k in channels if k not in self.output_names]
        if unnamed or set(self.output_names) - set(channels):
            odd = unnamed[0] if unnamed else sorted(set(self.output_names) - set(channels))[0]
            raise ArmrobotError(f"{type(self).__name__}: outputs: expected one output prefix per channel "
                                f"({', '.join(channels)}), got {odd!r} {'without one' if unnamed else 'that is no channel'}")
        self.inputs = tuple(f"{k}.{s}" for k in channels for s in ("phi", "w"))
        self.outputs = tuple(f"{self.output_names[k]}.tau" for k in channels)

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def step(self, t: float, values: dict[str, float]) -> dict[str, float]:
        """Torques (N·m) by output name."""
        out = {}
        try:
            for k, ref in self.channels.items():
                q, w, ff = ref.at(t)
                out[f"{self.output_names[k]}.tau"] = (ff + self.kp * (q - values[f"{k}.phi"])
                                                       + self.kd * (w - values[f"{k}.w"]))
        except KeyError as e:
            raise ArmrobotError(f"{type(self).__name__}: input {e.args[0]!r} was not given (its inputs: "
                                f"{', '.join(self.inputs)})") from None
        return out

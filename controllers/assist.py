"""Adaptive assist-as-needed control after Wolbrecht, Chan, Reinkensmeyer and Bobrow (2008),
"Optimizing compliant, model-based robotic assistance to promote neurorehabilitation",
IEEE Trans. Neural Syst. Rehabil. Eng. 16(3):286–297.

Per channel c (``robot.motorN``: ``.phi`` rad, ``.w`` rad/s in, ``.tau`` N·m out), with the
tracking error e = phi − phi_ref and the sliding variable s = (w − w_ref) + λ·e:

    tau_c = Σ_i g_i(phi) · a_ci − K_D · s_c                   (control law)
    da_ci/dt = − Γ · g_i(phi) · s_c − a_ci / τ_f              (adaptive law with forgetting)

g_i are Gaussian radial basis functions of the measured angles, centred on a grid over
the reference's range (`grid` per channel, widths one grid spacing): Y·a is the learnt
model of the force the subject lacks along the path. The first term of the adaptive law
is the standard Slotine–Li gradient law; the forgetting term −a/τ_f is the paper's
assist-as-needed modification: where the error is small the assistance decays with time
constant τ_f, so the robot does only what the subject cannot.

Simplified against the paper: joint space (the two motor angles) instead of the hand's
workspace; the regressor holds only the RBF model of the subject's force, no model of
the robot's own dynamics (the plant is a simulation whose dynamics the PD part handles);
one scalar Γ (the paper's Γ⁻¹ is a diagonal gain matrix); and the law is integrated once
per sample by explicit Euler, with the values of that sample.
"""

from __future__ import annotations

import numpy as np

from .table import MOTORS, Table, reference_from_trial

KD = 1.5  # N·m·s/rad: the default K_D of build-controller-fmu assist-as-needed and this class


class AssistAsNeeded:
    """The `assist-as-needed` controller (its controller FMU computes the same in C)."""

    kind = "assist-as-needed"

    def __init__(self, reference: Table | None = None, kd: float = KD, lam: float = 20.0, gain: float = 20.0,
                 forgetting: float = 1.0, grid: int = 4, trial: str | None = None, step_size: float | None = None,
                 channels: tuple[str, ...] = tuple(f"robot.{m}" for m in MOTORS)):
        if reference is None:
            if trial is None:
                raise TypeError("AssistAsNeeded needs a reference table or a trial file (trial=...)")
            reference = reference_from_trial(trial)
        self.table, self.channel_names, self.step_size = reference, tuple(channels), step_size
        self.parameters = {"kd": float(kd), "lam": float(lam), "gain": float(gain), "forgetting": float(forgetting)}
        self.inputs = tuple(f"{c}.{s}" for c in self.channel_names for s in ("phi", "w"))
        self.outputs = tuple(f"{c}.tau" for c in self.channel_names)
        self.centres, self.widths = rbf_grid(reference, self.channel_names, int(grid))
        self.reset()

    def reset(self) -> None:
        """No assistance learnt yet."""
        self.weights = np.zeros((len(self.channel_names), len(self.centres)))
        self._last: float | None = None

    def basis(self, phi: np.ndarray) -> np.ndarray:
        """The RBF activations g_i at the measured angles `phi` (rad)."""
        return np.exp(-0.5 * np.sum(((phi - self.centres) / self.widths) ** 2, axis=1))

    def step(self, t: float, values: dict[str, float]) -> dict[str, float]:
        """Adapt over the interval since the last sample, then the torques at `t` (N·m)."""
        p = self.parameters
        phi = np.array([values[f"{c}.phi"] for c in self.channel_names])
        w = np.array([values[f"{c}.w"] for c in self.channel_names])
        ref = np.array([self.table.value(f"{c}.phi", t) for c in self.channel_names])
        rate = np.array([self.table.value(f"{c}.w", t) for c in self.channel_names])
        s = (w - rate) + p["lam"] * (phi - ref)
        g = self.basis(phi)
        if self._last is not None:
            dt = t - self._last
            self.weights = self.weights + dt * (-p["gain"] * np.outer(s, g) - self.weights / p["forgetting"])
        self._last = t
        tau = self.weights @ g - p["kd"] * s
        return {f"{c}.tau": float(tau[k]) for k, c in enumerate(self.channel_names)}


def rbf_grid(reference: Table, channels: tuple[str, ...], n: int) -> tuple[np.ndarray, np.ndarray]:
    """RBF centres (n^channels × channels, rad) on a grid over the reference's angle range,
    widths one grid spacing (a flat range gets a 0.1 rad wide cell)."""
    axes, widths = [], []
    for c in channels:
        q = reference.columns[f"{c}.phi"]
        lo, hi = float(q.min()), float(q.max())
        if hi - lo < 1e-6:
            lo, hi = lo - 0.05, hi + 0.05
        axes.append(np.linspace(lo, hi, n) if n > 1 else np.array([(lo + hi) / 2]))
        widths.append((hi - lo) / max(n - 1, 1))
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([m.ravel() for m in mesh]), np.array(widths)

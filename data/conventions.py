"""Angle and torque conventions of recorded Kinarm data.

Kinarm (Dexterit-E): L1Ang, L2Ang are global segment angles; shoulder = L1Ang,
elbow = L2Ang - L1Ang; TSHO = T1 - T2, TELB = T2 (KINARM analysis software).
The study's Eq. 3–4 define motor angles m1, m2 with shoulder = m1 + m2,
elbow = m2, and torques τ_shoulder = τ_m1 + τ_m2, τ_elbow = τ_m2. Equating the
joint quantities maps one convention onto the other.
"""

from __future__ import annotations

import numpy as np


def study_to_kinarm_angles(m1: np.ndarray, m2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Study motor angles (rad) -> Kinarm L1Ang, L2Ang (rad)."""
    shoulder, elbow = m1 + m2, m2
    return shoulder, shoulder + elbow


def kinarm_to_study_angles(l1: np.ndarray, l2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinarm L1Ang, L2Ang (rad) -> study motor angles (rad)."""
    shoulder, elbow = l1, l2 - l1
    return shoulder - elbow, elbow


def kinarm_to_study_torques(t1: np.ndarray, t2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinarm motor torques T1, T2 (N·m) -> study motor torques with the same joint torques."""
    shoulder, elbow = t1 - t2, t2
    return shoulder - elbow, elbow


def study_to_kinarm_torques(m1: np.ndarray, m2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Study motor torques (N·m) -> Kinarm T1, T2 with the same joint torques."""
    shoulder, elbow = m1 + m2, m2
    return shoulder + elbow, elbow

"""Angle and torque conventions of recorded Kinarm data.

Kinarm (Dexterit-E): L1Ang, L2Ang are global segment angles; shoulder = L1Ang,
elbow = L2Ang - L1Ang; TSHO = T1 - T2, TELB = T2 (KINARM analysis software).
The study's Eq. 3–4 define motor angles m1, m2 with shoulder = m1 + m2,
elbow = m2, and torques τ_shoulder = τ_m1 + τ_m2, τ_elbow = τ_m2. Equating the
joint quantities gives two linear maps from the study's convention to Kinarm's:
angles (L1, L2) = (m1 + m2, m1 + 2 m2), torques (T1, T2) = (τ1 + 2 τ2, τ2).
"""

from __future__ import annotations

import numpy as np

CONVENTIONS = ("kinarm", "study")
# study -> Kinarm, applied to the pair (first, second)
_ANGLES = np.array([[1.0, 1.0], [1.0, 2.0]])
_TORQUES = np.array([[1.0, 2.0], [0.0, 1.0]])
ANGLE_KEYS, TORQUE_KEYS = ("L1Ang", "L2Ang"), ("motor1", "motor2")


def _map(matrix: np.ndarray, a, b) -> tuple[np.ndarray, np.ndarray]:
    return matrix[0, 0] * a + matrix[0, 1] * b, matrix[1, 0] * a + matrix[1, 1] * b


def study_to_kinarm_angles(m1, m2) -> tuple[np.ndarray, np.ndarray]:
    """Study motor angles (rad) -> Kinarm L1Ang, L2Ang (rad)."""
    return _map(_ANGLES, m1, m2)


def kinarm_to_study_angles(l1, l2) -> tuple[np.ndarray, np.ndarray]:
    """Kinarm L1Ang, L2Ang (rad) -> study motor angles (rad)."""
    return _map(np.linalg.inv(_ANGLES), l1, l2)


def study_to_kinarm_torques(m1, m2) -> tuple[np.ndarray, np.ndarray]:
    """Study motor torques (N·m) -> Kinarm T1, T2 with the same joint torques."""
    return _map(_TORQUES, m1, m2)


def kinarm_to_study_torques(t1, t2) -> tuple[np.ndarray, np.ndarray]:
    """Kinarm motor torques T1, T2 (N·m) -> study motor torques with the same joint torques."""
    return _map(np.linalg.inv(_TORQUES), t1, t2)


def _convert(values: dict, keys: tuple[str, str], matrix: np.ndarray, convention: str) -> dict:
    if convention == "kinarm":
        return values
    a, b = _map(matrix, values[keys[0]], values[keys[1]])
    return {keys[0]: a, keys[1]: b}


def angles_to_kinarm(angles: dict, convention: str) -> dict:
    """{'L1Ang', 'L2Ang'} (rad, rad/s or rad/s²) recorded in `convention` -> Kinarm's convention."""
    return _convert(angles, ANGLE_KEYS, _ANGLES, convention)


def angles_from_kinarm(angles: dict, convention: str) -> dict:
    """Inverse of :func:`angles_to_kinarm`."""
    return _convert(angles, ANGLE_KEYS, np.linalg.inv(_ANGLES), convention)


def torques_to_kinarm(torques: dict, convention: str) -> dict:
    """{'motor1', 'motor2'} torques (N·m) recorded in `convention` -> Kinarm's convention."""
    return _convert(torques, TORQUE_KEYS, _TORQUES, convention)


def torques_from_kinarm(torques: dict, convention: str) -> dict:
    """Inverse of :func:`torques_to_kinarm`."""
    return _convert(torques, TORQUE_KEYS, np.linalg.inv(_TORQUES), convention)


def joint_angles(l1, l2, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Kinarm shoulder and elbow angles (rad) from L1Ang, L2Ang; the left side is mirrored."""
    sign, offset = (1.0, 0.0) if side == "right" else (-1.0, np.pi)
    return sign * (np.asarray(l1) - offset), sign * (np.asarray(l2) - np.asarray(l1))


def joint_torques(t1, t2, side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Kinarm joint torques TSHO = T1 - T2, TELB = T2 (N·m), negated on the left side."""
    sign = 1.0 if side == "right" else -1.0
    return sign * (np.asarray(t1) - np.asarray(t2)), sign * np.asarray(t2)

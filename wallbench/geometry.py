"""Small rigid-body helpers. Quaternions are (w, x, y, z) as in MuJoCo; angles in radians.

Euler angles everywhere in wallbench are roll-pitch-yaw about the fixed axes x, y, z
(``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``), the convention of the WALL-OSS
``*_ee_rotation`` fields.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


def rpy_to_mat(rpy: Vec) -> Vec:
    """Roll-pitch-yaw (fixed axes x, y, z) to a 3x3 rotation matrix."""
    r, p, y = float(rpy[0]), float(rpy[1]), float(rpy[2])
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def mat_to_rpy(mat: Vec) -> Vec:
    """3x3 rotation matrix to roll-pitch-yaw (fixed axes x, y, z); pitch in [-pi/2, pi/2]."""
    return np.array(rpy_of_rows(np.asarray(mat).tolist()))


def rpy_of_rows(m: list[list[float]]) -> tuple[float, float, float]:
    """``mat_to_rpy`` on a rotation matrix given as nested Python lists (the per-step fast path)."""
    sp = -min(1.0, max(-1.0, m[2][0]))
    pitch = math.asin(sp)
    if abs(sp) < 1.0 - 1e-9:
        return math.atan2(m[2][1], m[2][2]), pitch, math.atan2(m[1][0], m[0][0])
    return 0.0, pitch, math.atan2(-m[0][1], m[1][1])  # gimbal lock: put everything into yaw


def quat_to_mat(quat: Vec) -> Vec:
    w, x, y, z = (float(v) for v in quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def mat_to_quat(mat: Vec) -> Vec:
    """3x3 rotation matrix to a unit quaternion (w, x, y, z) with w >= 0."""
    m = mat
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return quat if quat[0] >= 0 else -quat


def axis_angle_to_mat(rotvec: Vec) -> Vec:
    """Rotation vector (axis * angle, radians) to a 3x3 matrix (Rodrigues)."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.eye(3)
    k = rotvec / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * (kx @ kx)


def mat_to_axis_angle(mat: Vec) -> Vec:
    """3x3 rotation matrix to a rotation vector (axis * angle), angle in [0, pi]."""
    cos = float(np.clip((np.trace(mat) - 1) / 2, -1.0, 1.0))
    angle = math.acos(cos)
    if angle < 1e-9:
        return np.zeros(3)
    if angle > math.pi - 1e-6:  # near pi: axis from the symmetric part
        axis = np.sqrt(np.maximum((np.diag(mat) + 1) / 2, 0))
        i = int(np.argmax(axis))
        axis[(i + 1) % 3] *= math.copysign(1, mat[i, (i + 1) % 3] + mat[(i + 1) % 3, i])
        axis[(i + 2) % 3] *= math.copysign(1, mat[i, (i + 2) % 3] + mat[(i + 2) % 3, i])
        return axis / np.linalg.norm(axis) * angle
    axis = np.array([mat[2, 1] - mat[1, 2], mat[0, 2] - mat[2, 0], mat[1, 0] - mat[0, 1]])
    return axis / (2 * math.sin(angle)) * angle


def wrap_angle(angle: float) -> float:
    """Wrap to (-pi, pi]."""
    a = math.fmod(angle + math.pi, 2 * math.pi)
    if a <= 0:
        a += 2 * math.pi
    return a - math.pi

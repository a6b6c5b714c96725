"""Closed-form forward and inverse kinematics of one six-joint leg.

The leg's joints, from the pelvis down, rotate about z, x, y, y, y, x (hip yaw, hip roll, hip pitch, knee,
ankle pitch, ankle roll). The three hip axes meet at the hip point h, the two ankle axes meet at the ankle
point a, the thigh has length l1 and the tibia length l2. Forward kinematics, with R_x, R_y, R_z the
elementary rotations:

    R_foot = R_z(q0) R_x(q1) R_y(q2) R_y(q3) R_y(q4) R_x(q5)
    a      = h + R_z(q0) R_x(q1) R_y(q2) [ (0, 0, -l1) + R_y(q3) (0, 0, -l2) ]

Inverse kinematics (the decomposition in Kajita et al., *Introduction to Humanoid Robotics*, section 2.5)
works in the foot frame, where the vector from the ankle to the hip, r = R_foot^T (h - a), depends only
on q3, q4, q5:

    cos q3 = (|r|^2 - l1^2 - l2^2) / (2 l1 l2)                         (knee, law of cosines; q3 >= 0)
    q5 = atan2(r_y, r_z)                                                (ankle roll)
    q4 = atan2(-l1 sin q3, l1 cos q3 + l2) - atan2(r_x, sqrt(r_y^2 + r_z^2))   (ankle pitch)

and the hip rotation R_hip = R_foot R_x(-q5) R_y(-q4 - q3) = R_z(q0) R_x(q1) R_y(q2) gives

    q1 = asin(R_hip[2, 1]),  q0 = atan2(-R_hip[0, 1], R_hip[1, 1]),  q2 = atan2(-R_hip[2, 0], R_hip[2, 2]).

Every function accepts leading batch dimensions (e.g. both legs at once).
"""

from __future__ import annotations

import numpy as np


def _rotation(angle: np.ndarray | float, axis: int) -> np.ndarray:
    """Rotation matrices about coordinate axis ``axis`` (0: x, 1: y, 2: z), shape ``(*angle.shape, 3, 3)``.

    Filled in place (the cheapest way for the walking engine's few small matrices, called every step)."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(c) + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3  # the rotated plane: (y, z) for x, (z, x) for y, (x, y) for z
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def rot_x(angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about x, shape ``(*angle.shape, 3, 3)``: [[1, 0, 0], [0, c, -s], [0, s, c]]."""
    return _rotation(angle, 0)


def rot_y(angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about y, shape ``(*angle.shape, 3, 3)``: [[c, 0, s], [0, 1, 0], [-s, 0, c]]."""
    return _rotation(angle, 1)


def rot_z(angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about z, shape ``(*angle.shape, 3, 3)``: [[c, -s, 0], [s, c, 0], [0, 0, 1]]."""
    return _rotation(angle, 2)


def leg_forward(q: np.ndarray, hip: np.ndarray, thigh: float, tibia: float) -> tuple[np.ndarray, np.ndarray]:
    """Ankle position and foot orientation of a leg with joint angles ``q``.

    Args:
        q: joint angles (hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll), shape ``(..., 6)``,
            radians.
        hip: hip point in the pelvis frame, shape ``(..., 3)`` (broadcast against ``q``'s batch shape).
        thigh, tibia: link lengths l1 and l2 in metres.

    Returns:
        ``(ankle, R_foot)``: ankle point, shape ``(..., 3)``, and foot rotation matrix, shape ``(..., 3, 3)``.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (6,):
        raise ValueError(f"q must have shape (..., 6), got {q.shape}")
    r_hip = rot_z(q[..., 0]) @ rot_x(q[..., 1]) @ rot_y(q[..., 2])
    down = np.array([0.0, 0.0, -1.0])
    knee_to_ankle = rot_y(q[..., 3]) @ (tibia * down)
    ankle = np.asarray(hip, dtype=float) + (r_hip @ (thigh * down + knee_to_ankle)[..., None])[..., 0]
    r_foot = r_hip @ rot_y(q[..., 3] + q[..., 4]) @ rot_x(q[..., 5])
    return ankle, r_foot


def leg_inverse(hip: np.ndarray, ankle: np.ndarray, r_foot: np.ndarray, thigh: float,
                tibia: float) -> np.ndarray:
    """Joint angles that put the ankle at ``ankle`` with foot orientation ``r_foot`` (module docstring).

    Args:
        hip: hip point, shape ``(..., 3)``, in the same frame as ``ankle`` and ``r_foot``.
        ankle: desired ankle point, shape ``(..., 3)``.
        r_foot: desired foot rotation matrix, shape ``(..., 3, 3)``.
        thigh, tibia: link lengths l1 and l2 in metres.

    Returns:
        Joint angles, shape ``(..., 6)``, with the knee bent forward (q3 >= 0). The solution is exact whenever
        the ankle is reachable (l1 - l2 <= |h - a| <= l1 + l2, and the hip above the ankle in the foot frame);
        a target out of reach is met with the leg fully stretched (or folded) towards it.
    """
    hip, ankle, r_foot = (np.asarray(x, dtype=float) for x in (hip, ankle, r_foot))
    if ankle.shape[-1:] != (3,) or r_foot.shape[-2:] != (3, 3):
        raise ValueError(f"ankle must have shape (..., 3) and r_foot (..., 3, 3), got {ankle.shape} and "
                         f"{r_foot.shape}")
    r = (np.swapaxes(r_foot, -1, -2) @ (hip - ankle)[..., None])[..., 0]
    length_sq = np.sum(r * r, axis=-1)
    cos_knee = np.minimum(np.maximum((length_sq - thigh**2 - tibia**2) / (2 * thigh * tibia), -1.0), 1.0)
    knee = np.arccos(cos_knee)
    ankle_roll = np.arctan2(r[..., 1], r[..., 2])
    ankle_pitch = (np.arctan2(-thigh * np.sin(knee), thigh * cos_knee + tibia)
                   - np.arctan2(r[..., 0], np.hypot(r[..., 1], r[..., 2])))
    r_hip = r_foot @ rot_x(-ankle_roll) @ rot_y(-ankle_pitch - knee)
    hip_roll = np.arcsin(np.minimum(np.maximum(r_hip[..., 2, 1], -1.0), 1.0))
    hip_yaw = np.arctan2(-r_hip[..., 0, 1], r_hip[..., 1, 1])
    hip_pitch = np.arctan2(-r_hip[..., 2, 0], r_hip[..., 2, 2])
    return np.stack([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], axis=-1)

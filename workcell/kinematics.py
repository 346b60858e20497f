"""Closed-form kinematics of one remote-centre-of-motion instrument.

Joint chain (see models/instrument.xml): R_tip = R_base Ry(yaw) Rx(pitch) Rz(roll) Rx(wp) Ry(wy);
the wrist point sits `insertion` metres from the trocar along the shaft; the tip site is a fixed
offset beyond the wrist in the tip frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workcell.exact import dot

ROLL, WRIST_PITCH, WRIST_YAW = 3, 4, 5
JOINT_MARGIN = 1e-3  # rad or m kept inside each joint range, so targets never press a stop


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


@dataclass(frozen=True)
class InstrumentGeometry:
    """Fixed geometry of one arm, read from the compiled model.

    trocar: (3,) world position of the remote centre, metres.
    base_rotation: (3, 3) world-from-base rotation; base +z points along the shaft at zero angles.
    tip_offset: (3,) tip site position in the wrist frame, metres.
    joint_ranges: (6, 2) lower/upper limits of yaw, pitch, insertion (m), roll, wrist pitch, yaw.
    """

    trocar: np.ndarray
    base_rotation: np.ndarray
    tip_offset: np.ndarray
    joint_ranges: np.ndarray


@dataclass(frozen=True)
class IkResult:
    """Joint targets for a tip pose, and whether any limit changed them."""

    joints: np.ndarray  # (6,) rad, except insertion in metres
    limited: bool
    limited_joints: tuple[int, ...]
    requested: np.ndarray  # (6,) the joints the pose asks for, before clamping


def forward(geom: InstrumentGeometry, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip position (3,) metres and world-from-tip rotation (3, 3) for joints q (6,)."""
    r_shaft = dot(dot(geom.base_rotation, rot_y(q[0])), rot_x(q[1]))
    wrist = geom.trocar + r_shaft[:, 2] * q[2]
    r_tip = dot(dot(dot(r_shaft, rot_z(q[3])), rot_x(q[4])), rot_y(q[5]))
    return wrist + dot(r_tip, geom.tip_offset), r_tip


def inverse(
    geom: InstrumentGeometry,
    tip_pos: np.ndarray,
    tip_rot: np.ndarray,
    *,
    previous_roll: float = 0.0,
) -> IkResult:
    """Joint targets placing the tip at `tip_pos` (metres) with rotation `tip_rot` (3, 3).

    Joints outside their ranges are clamped (the returned flag says so). Roll is taken as the
    equivalent angle nearest to `previous_roll`, so the shaft never spins through 2 pi.
    """
    wrist = tip_pos - dot(tip_rot, geom.tip_offset)
    v = dot(geom.base_rotation.T, wrist - geom.trocar)
    vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
    insertion = math.sqrt(vx * vx + vy * vy + vz * vz)
    scale = 1.0 / max(insertion, 1e-9)
    pitch = -math.asin(min(1.0, max(-1.0, vy * scale)))
    yaw = math.atan2(vx, vz)
    r_shaft = dot(dot(geom.base_rotation, rot_y(yaw)), rot_x(pitch))
    m = dot(r_shaft.T, tip_rot).tolist()  # = Rz(roll) Rx(wp) Ry(wy)
    wrist_pitch = math.asin(min(1.0, max(-1.0, m[2][1])))
    roll = math.atan2(-m[0][1], m[1][1])
    wrist_yaw = math.atan2(-m[2][0], m[2][2])
    roll += 2 * math.pi * round((previous_roll - roll) / (2 * math.pi))
    q = (yaw, pitch, insertion, roll, wrist_pitch, wrist_yaw)
    clamped = []
    limited = []
    for i, (value, (lo, hi)) in enumerate(zip(q, geom.joint_ranges.tolist(), strict=True)):
        inside = min(max(value, lo + JOINT_MARGIN), hi - JOINT_MARGIN)
        clamped.append(inside)
        if inside != value:
            limited.append(i)
    return IkResult(np.array(clamped), bool(limited), tuple(limited), np.array(q))

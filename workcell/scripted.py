"""Scripted operators: tip waypoints in the world, played through the Phantom devices.

A script is a list of `Waypoint`s per arm (time, tip pose, gripper); between waypoints the tip
moves along a smooth (minimum-jerk-like smoothstep) path. `ScriptedOperator` turns the tip path
into stylus poses with the inverse of the teleoperation mapping, so scripted demonstrations go
through exactly the same input path as a human at the device.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from workcell.phantom import PhantomSample
from workcell.teleop import TeleopSettings, device_pose_for_tip
from workcell.workcell import mat_to_quat, quat_to_mat

# Jaws pointing straight down, opening along world y: a grasp of a thread lying along x.
JAWS_DOWN_WXYZ = np.array([0.0, 1.0, 0.0, 0.0])


@dataclass(frozen=True)
class Waypoint:
    """Where the tip should be at time `t` (seconds): position (3,) m, world-from-tip wxyz.

    `grip_closed` is the gripper command from this waypoint until the next one; the jaws need
    about 0.2 s to close, so hold the pose for a while after a waypoint that closes them.
    """

    t: float
    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    grip_closed: bool = False


class TipPath:
    """Smooth interpolation through waypoints; held before the first and after the last."""

    def __init__(self, waypoints: Sequence[Waypoint]) -> None:
        if not waypoints:
            raise ValueError("a tip path needs at least one waypoint")
        times = np.array([w.t for w in waypoints], dtype=float)
        if np.any(np.diff(times) <= 0):
            raise ValueError(f"waypoint times must increase, got {times.tolist()}")
        self.waypoints = list(waypoints)
        self._times = times
        self._positions = np.array([w.position for w in waypoints], dtype=float)
        quats = np.array([w.quat for w in waypoints], dtype=float)
        quats /= np.linalg.norm(quats, axis=1, keepdims=True)
        for k in range(1, len(quats)):  # shortest arcs between consecutive waypoints
            if np.dot(quats[k - 1], quats[k]) < 0:
                quats[k] = -quats[k]
        self._quats = quats

    @property
    def end_time(self) -> float:
        return float(self._times[-1])

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """Tip position (3,) m, rotation (3, 3) and gripper command at time t."""
        k = int(np.searchsorted(self._times, t, side="right")) - 1
        if k < 0:
            w = self.waypoints[0]
            return self._positions[0].copy(), quat_to_mat(w.quat), w.grip_closed
        if k >= len(self._times) - 1:
            w = self.waypoints[-1]
            return self._positions[-1].copy(), quat_to_mat(w.quat), w.grip_closed
        t0, t1 = self._times[k], self._times[k + 1]
        s = (t - t0) / (t1 - t0)
        s = s * s * (3.0 - 2.0 * s)  # zero velocity at both waypoints
        position = (1 - s) * self._positions[k] + s * self._positions[k + 1]
        rotation = quat_to_mat(_slerp(self._quats[k], self._quats[k + 1], s))
        return position, rotation, self.waypoints[k].grip_closed


class ScriptedOperator:
    """Stylus readings that make the tip follow a `TipPath` (a `ScriptedSource` function).

    The stylus engages at the device origin while the tip is at the path's first waypoint.
    """

    def __init__(self, path: TipPath, settings: TeleopSettings) -> None:
        self.path = path
        self.settings = settings
        first = path.waypoints[0]
        self._anchor = (np.asarray(first.position, dtype=float), quat_to_mat(first.quat))

    def __call__(self, t: float) -> PhantomSample:
        position, rotation, closed = self.path.at(t)
        dev_pos, dev_rot = device_pose_for_tip(self.settings, self._anchor, (position, rotation))
        return PhantomSample(dev_pos, mat_to_quat(dev_rot), button=closed)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (same hemisphere), s in [0, 1]."""
    cos_angle = min(1.0, float(np.dot(q0, q1)))
    angle = np.arccos(cos_angle)
    if angle < 1e-9:
        return q0.copy()
    return (np.sin((1 - s) * angle) * q0 + np.sin(s * angle) * q1) / np.sin(angle)

"""The two simulated Phantom styluses as the page shows them: a gizmo pose in the world frame,
checked, turned into the device frame and read by a `PhantomDevice` at 1 kHz.

A gizmo stands for the stylus: moving it by d moves the tip by `scale` * d (the teleoperation
mapping of workcell/teleop.py does the scaling and the clutch). Poses from the page are checked
here first: non-finite or zero-length values are refused (the last good pose is kept), positions
outside the stylus workspace are clamped to it. Each problem is reported as a `StylusProblem`.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from workcell.phantom import PhantomSample
from workcell.teleop import DEVICE_TO_WORLD
from workcell.workcell import mat_to_quat, quat_to_mat

# Half-extent of the stylus workspace around its home pose, world axes, metres: with the default
# scale 0.4 it spans more than the instrument workspace box (0.19 x 0.13 x 0.08 m).
STYLUS_HALF_RANGE_M = (0.25, 0.2, 0.2)


@dataclass(frozen=True)
class StylusProblem:
    """An input from the page that was refused or changed."""

    arm: str
    kind: str  # "refused" (kept the last good pose) or "clamped" (held at the workspace edge)
    detail: str


@dataclass(frozen=True)
class CheckedPose:
    """A stylus pose fit to use: position (3,) m world, quaternion wxyz, and what was done."""

    position: np.ndarray
    wxyz: np.ndarray
    problem: StylusProblem | None


def check_pose(
    arm: str,
    position: npt.ArrayLike,
    wxyz: npt.ArrayLike,
    *,
    home_m: np.ndarray,
    last_good: tuple[np.ndarray, np.ndarray],
) -> CheckedPose:
    """Refuse non-finite or degenerate poses, clamp positions to the stylus workspace.

    Args:
        arm: "left" or "right", for the report.
        position: (3,) metres, world frame, as the page sent it.
        wxyz: (4,) world-from-stylus quaternion as the page sent it.
        home_m: (3,) centre of the stylus workspace, metres.
        last_good: the pose kept when this one is refused.
    """
    try:
        pos = np.asarray(position, dtype=float).reshape(3)
        quat = np.asarray(wxyz, dtype=float).reshape(4)
    except (TypeError, ValueError) as err:
        return CheckedPose(*last_good, StylusProblem(arm, "refused", f"unreadable pose: {err}"))
    values = pos.tolist() + quat.tolist()
    if not all(map(math.isfinite, values)):
        detail = f"non-finite pose position={pos.tolist()} wxyz={quat.tolist()}"
        return CheckedPose(*last_good, StylusProblem(arm, "refused", detail))
    norm = float(np.linalg.norm(quat))
    if norm < 1e-6:
        return CheckedPose(*last_good, StylusProblem(arm, "refused", f"zero quaternion {quat}"))
    half = np.asarray(STYLUS_HALF_RANGE_M)
    clamped = np.clip(pos, home_m - half, home_m + half)
    problem = None
    if not np.array_equal(clamped, pos):
        problem = StylusProblem(
            arm,
            "clamped",
            f"position {np.round(pos, 4).tolist()} m outside the stylus workspace "
            f"(home +- {list(STYLUS_HALF_RANGE_M)} m), held at {np.round(clamped, 4).tolist()}",
        )
    return CheckedPose(clamped, quat / norm, problem)


class StylusSource:
    """A Phantom source fed from the page: the latest checked gizmo pose and two buttons.

    The gizmo's world pose maps to the device frame by DEVICE_TO_WORLD (device x right, y up,
    z toward the operator), relative to `home_m`. `reanchor()` reports the clutch held for one
    reading, so the teleoperation mapping re-anchors without a jump (after a scale change).
    """

    def __init__(self, arm: str, home_m: np.ndarray, home_wxyz: np.ndarray) -> None:
        self.arm = arm
        self.home_m = np.asarray(home_m, dtype=float).copy()
        self._lock = threading.Lock()
        self._pose = (self.home_m.copy(), np.asarray(home_wxyz, dtype=float).copy())
        self.grip_closed = False
        self.clutch = False
        self._reanchor = False
        self._version = 0
        self._cached_key: tuple[int, bool, bool] | None = None
        self._cached = PhantomSample(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))

    @property
    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The last accepted gizmo pose: position (3,) m world, wxyz."""
        with self._lock:
            return self._pose[0].copy(), self._pose[1].copy()

    def offer(self, position: npt.ArrayLike, wxyz: npt.ArrayLike) -> StylusProblem | None:
        """Check a gizmo pose from the page and use it (or not); returns what was wrong."""
        with self._lock:
            checked = check_pose(self.arm, position, wxyz, home_m=self.home_m, last_good=self._pose)
            old_pos, old_wxyz = self._pose
            if not (
                np.array_equal(checked.position, old_pos) and np.array_equal(checked.wxyz, old_wxyz)
            ):
                self._pose = (checked.position, checked.wxyz)
                self._version += 1
        return checked.problem

    def reset(self, home_m: np.ndarray, home_wxyz: np.ndarray) -> None:
        with self._lock:
            self.home_m = np.asarray(home_m, dtype=float).copy()
            self._pose = (self.home_m.copy(), np.asarray(home_wxyz, dtype=float).copy())
            self._version += 1
        self._reanchor = True

    def reanchor(self) -> None:
        self._reanchor = True

    def read(self, t: float) -> PhantomSample:
        """The device reading (position (3,) m and quaternion, device frame) at any time."""
        clutch = self.clutch or self._reanchor
        self._reanchor = False
        with self._lock:
            pose, version = self._pose, self._version
        key = (version, self.grip_closed, clutch)
        if key != self._cached_key:  # the pose changes at page rates, not at 1 kHz
            position, wxyz = pose
            device_pos = DEVICE_TO_WORLD.T @ (position - self.home_m)
            device_rot = DEVICE_TO_WORLD.T @ quat_to_mat(wxyz) @ DEVICE_TO_WORLD
            self._cached = PhantomSample(
                device_pos, mat_to_quat(device_rot), self.grip_closed, clutch
            )
            self._cached_key = key
        return self._cached

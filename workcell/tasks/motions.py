"""Motion building blocks for phases: smooth moves, holds, turns of the jaws, all per tick.

Each is a generator: `yield from move(ctx, ...)` inside a phase. Positions are metres in the
world frame; rotations world-from-tip; durations nominal seconds, scaled by `ctx.duration`.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import numpy.typing as npt

from workcell.exact import arccos, cos, dot, norm, sin
from workcell.tasks.operator import TICK_S, TaskContext
from workcell.workcell import mat_to_quat, quat_to_mat

GRASP_HEIGHT = 0.0012  # m, tip site above a bead centre when the jaws close on it
CLOSE_TIME = 0.4  # s for the jaw ramp to close on the thread (JAW_SPEED in workcell.py)
OPEN_TIME = 0.3  # s to open the jaws off the thread


def jaws_down(yaw: float, *, tilt: npt.ArrayLike | None = None) -> np.ndarray:
    """World-from-tip rotation: jaws pointing down (or along `tilt`), tip x axis at `yaw`.

    The tip x axis is the direction the thread leaves a grasp (across the jaws), so `yaw` is
    the heading of the grasped thread, rad about world z from world x.
    """
    z = np.array([0.0, 0.0, -1.0]) if tilt is None else np.asarray(tilt, dtype=float)
    z = z / norm(z)
    x = np.array([cos(yaw), sin(yaw), 0.0])
    x = x - dot(x, z) * z
    x /= norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    if dot(q0, q1) < 0:
        q1 = -q1
    angle = float(arccos(min(1.0, float(dot(q0, q1)))))
    if angle < 1e-9:
        return q1
    return (sin((1 - s) * angle) * q0 + sin(s * angle) * q1) / sin(angle)


def _ticks(ctx: TaskContext, nominal_s: float) -> int:
    return max(1, round(ctx.duration(nominal_s) / TICK_S))


def _progress(ctx: TaskContext, nominal_s: float) -> Iterator[float]:
    """Per tick of a move, its progress 0..1 on a smooth time law (zero end velocities)."""
    n = _ticks(ctx, nominal_s)
    for k in range(n):
        s = (k + 1) / n
        yield s * s * (3 - 2 * s)


def move(
    ctx: TaskContext,
    arm: str,
    position: npt.ArrayLike,
    rotation: np.ndarray | None = None,
    nominal_s: float = 0.5,
    *,
    grip_closed: bool | None = None,
) -> Iterator[None]:
    """Straight line with a smooth (zero end velocity) time law; slerped rotation."""
    target = ctx.targets[arm]
    p0, p1 = target.position.copy(), np.asarray(position, dtype=float)
    q0 = mat_to_quat(target.rotation)
    q1 = q0 if rotation is None else mat_to_quat(rotation)
    if grip_closed is not None:
        target.grip_closed = grip_closed
    for s in _progress(ctx, nominal_s):
        target.position = p0 + s * (p1 - p0)
        target.rotation = quat_to_mat(_slerp(q0, q1, s))
        yield


def turn_down(
    ctx: TaskContext,
    arm: str,
    position: npt.ArrayLike,
    yaws: tuple[float, float],
    nominal_s: float,
    *,
    grip_closed: bool | None = None,
) -> Iterator[None]:
    """Like `move` with the jaws pointing down, turning the yaw from yaws[0] to yaws[1] (rad).

    Unlike a slerp this turns by more than half a turn when asked, winding the roll joint. The
    rotation starts from the current one and blends into the turning target over the move, so
    the tip never jumps (an operator's hand does not).
    """
    target = ctx.targets[arm]
    p0, p1 = target.position.copy(), np.asarray(position, dtype=float)
    q0 = mat_to_quat(target.rotation)
    if grip_closed is not None:
        target.grip_closed = grip_closed
    for s in _progress(ctx, nominal_s):
        target.position = p0 + s * (p1 - p0)
        turning = mat_to_quat(jaws_down(yaws[0] + s * (yaws[1] - yaws[0])))
        blend = min(1.0, 2.0 * s)  # reach the turning target half-way, then follow it
        target.rotation = quat_to_mat(_slerp(q0, turning, blend))
        yield


def hold(
    ctx: TaskContext, nominal_s: float, *, grip: dict[str, bool] | None = None
) -> Iterator[None]:
    """Keep every target for a while, optionally changing gripper commands first."""
    for arm, closed in (grip or {}).items():
        ctx.targets[arm].grip_closed = closed
    for _ in range(_ticks(ctx, nominal_s)):
        yield


def jitter(ctx: TaskContext, stream: str, scale: float) -> np.ndarray:
    """A (3,) random horizontal offset, metres, for a via point (seeded per demo and purpose,
    drawn again for each further take of a phase)."""
    offset = ctx.rng(stream).normal(0.0, scale, size=3)
    offset[2] = 0.0
    return offset

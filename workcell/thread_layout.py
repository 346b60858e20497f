"""Where the thread lies when a scene starts: the stitch point and the heading on the pad.

The MJCF places the stitch (`thread/anchor_link`) and lays the thread straight along -x. Tasks
move the whole task frame, so they move the stitch (a model parameter: the static body's
position) and lay the beads straight from it along another heading (the state: slide-joint
positions). Segment lengths stay those of the model, so the tendon equalities and the flex's
rest shape hold at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from workcell.exact import arctan2, cos, norm, sin
from workcell.exceptions import InputError

PAD_HALF_SIZE = (0.10, 0.07)  # m, footprint of the tissue pad (scene.xml)


@dataclass(frozen=True)
class ThreadPose:
    """Stitch point on the pad (x, y metres, world) and heading of the free thread (rad)."""

    x: float
    y: float
    heading: float

    def to_list(self) -> list[float]:
        return [self.x, self.y, self.heading]


def default_pose(model: mujoco.MjModel) -> ThreadPose:
    """The pose the MJCF itself describes."""
    anchor = model.body("thread/anchor_link")
    first = model.body("thread/bead1_link")
    direction = model.body_pos[first.id] - model.body_pos[anchor.id]
    return ThreadPose(
        float(model.body_pos[anchor.id][0]),
        float(model.body_pos[anchor.id][1]),
        float(arctan2(direction[1], direction[0])),
    )


def apply_pose(model: mujoco.MjModel, data: mujoco.MjData, pose: ThreadPose) -> None:
    """Move the stitch and lay the thread straight along the heading, at rest.

    Changes `model` (the stitch body's position), so every workcell sharing the model sees it.

    Raises:
        InputError: the stitch is off the pad, or the laid thread leaves the pad.
    """
    anchor = model.body("thread/anchor_link").id
    beads: list[int] = []
    while (
        b := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"thread/bead{len(beads) + 1}_link")
    ) >= 0:
        beads.append(b)
    nodes0 = model.body_pos[[anchor, *beads]]
    spacing = norm(np.diff(nodes0, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(spacing)])
    direction = np.array([cos(pose.heading), sin(pose.heading), 0.0])
    start = np.array([pose.x, pose.y, nodes0[0, 2]])
    nodes = start + along[:, None] * direction
    hx, hy = PAD_HALF_SIZE
    if np.any(np.abs(nodes[:, 0]) > hx) or np.any(np.abs(nodes[:, 1]) > hy):
        raise InputError(f"thread pose {pose} lays the thread off the {2 * hx} x {2 * hy} m pad")
    model.body_pos[anchor] = start
    for k, body in enumerate(beads, start=1):
        joint = model.body_jntadr[body]
        adr = model.jnt_qposadr[joint]
        data.qpos[adr : adr + 3] = nodes[k] - model.body_pos[body]
        data.qvel[model.jnt_dofadr[joint] : model.jnt_dofadr[joint] + 3] = 0.0
    mujoco.mj_forward(model, data)

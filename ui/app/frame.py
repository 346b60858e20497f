"""What the physics thread hands the drawing thread: one snapshot of everything shown."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np


@dataclass(frozen=True)
class SceneLayout:
    """Which parts of the model move and how the thread is found, computed once per model.

    moving_geoms: (G,) ids of drawn geoms on bodies that can move, in drawing order.
    static_geoms: (S,) ids of drawn geoms welded to the world.
    thread_vertices: (flex id, first vertex, vertex count) per 1-D flex (the suture thread).
    """

    moving_geoms: np.ndarray
    static_geoms: np.ndarray
    thread_vertices: tuple[tuple[int, int, int], ...]

    @classmethod
    def of(cls, model: mujoco.MjModel, *, max_group: int = 3) -> SceneLayout:
        """Geoms of groups 0..max_group, except those on flex vertex bodies (drawn as lines)."""
        flex_bodies = set(model.flex_vertbodyid.tolist())
        moving: list[int] = []
        static: list[int] = []
        for g in range(model.ngeom):
            body = int(model.geom_bodyid[g])
            if model.geom_group[g] > max_group or body in flex_bodies:
                continue
            (static if model.body_weldid[body] == 0 else moving).append(g)
        threads = tuple(
            (f, int(model.flex_vertadr[f]), int(model.flex_vertnum[f]))
            for f in range(model.nflex)
            if model.flex_dim[f] == 1
        )
        return cls(np.array(moving, dtype=int), np.array(static, dtype=int), threads)


@dataclass(frozen=True)
class ArmReadout:
    """One arm's state as shown: tip (3,) m world, shaft force (3,) N instrument frame."""

    tip_m: np.ndarray
    force_n: np.ndarray
    grip_opening: float  # 0 closed .. 1 open
    grip_closed: bool  # the command
    clutch: bool
    workspace_clamped: bool


@dataclass(frozen=True)
class RecordingStatus:
    """The recording in progress: file, task, operator, seconds of simulation recorded."""

    path: str
    task: str
    operator: str
    duration_s: float


@dataclass(frozen=True)
class Frame:
    """One snapshot of the simulation, taken between physics ticks.

    geom_pos: (G, 3) m and geom_mat: (G, 9) world poses of `SceneLayout.moving_geoms`.
    threads: one (K, 3) array of vertex positions, metres, per thread.
    """

    sim_time_s: float
    rtf: float
    geom_pos: np.ndarray
    geom_mat: np.ndarray
    threads: tuple[np.ndarray, ...]
    arms: dict[str, ArmReadout]
    scale: float
    recording: RecordingStatus | None
    events: dict[str, int] = field(default_factory=dict)

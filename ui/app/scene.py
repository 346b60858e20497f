"""Drawing the MJCF scene in viser: static geoms once, moving geoms as batched meshes (one node
per distinct shape and colour, so a frame costs a few messages), the thread as line segments and
each tip's recent path as a trail."""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np
import viser

from ui.app.frame import Frame, SceneLayout
from ui.app.geometry import geom_mesh

THREAD_RGB = (40, 60, 230)
THREAD_THICKNESS_PX = 3.0  # screen pixels: the 0.8 mm suture would be under 2 px wide
TRAIL_RGB = {"left": (60, 200, 90), "right": (230, 140, 30)}
TRAIL_THICKNESS_PX = 3.0
TRAIL_POINTS = 150  # tip positions kept per arm (the last 3-5 s of motion)


def mats_to_wxyz(mats: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions wxyz of (N, 9) row-major rotation matrices."""
    out = np.empty((len(mats), 4))
    for k, m in enumerate(mats):
        mujoco.mju_mat2Quat(out[k], np.ascontiguousarray(m, dtype=float))
    return out


class SceneDrawer:
    """Adds the model's geometry to `scene` and moves it to each `Frame`."""

    def __init__(
        self,
        scene: viser.SceneApi,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        layout: SceneLayout,
    ) -> None:
        self.layout = layout
        for g in layout.static_geoms:
            mesh = geom_mesh(model, int(g))
            if mesh is None:
                continue
            wxyz = mats_to_wxyz(data.geom_xmat[g][None])[0]
            scene.add_mesh_simple(
                f"/workcell/static/geom{int(g)}",
                mesh.vertices,
                mesh.faces,
                color=mesh.rgb,
                position=data.geom_xpos[g].copy(),
                wxyz=wxyz,
                cast_shadow=False,
                receive_shadow=False,
            )
        # moving geoms grouped by shape and colour: indices into layout.moving_geoms
        groups: dict[tuple[object, ...], list[int]] = {}
        meshes = {}
        for k, g in enumerate(layout.moving_geoms):
            mesh = geom_mesh(model, int(g))
            if mesh is None:
                continue
            groups.setdefault(mesh.key, []).append(k)
            meshes[mesh.key] = mesh
        self._batches: list[tuple[np.ndarray, viser.BatchedMeshHandle]] = []
        pos = data.geom_xpos[layout.moving_geoms]
        wxyz = mats_to_wxyz(data.geom_xmat[layout.moving_geoms])
        for n, (key, members) in enumerate(groups.items()):
            index = np.array(members)
            mesh = meshes[key]
            handle = scene.add_batched_meshes_simple(
                f"/workcell/moving/group{n}",
                mesh.vertices,
                mesh.faces,
                batched_wxyzs=wxyz[index],
                batched_positions=pos[index],
                batched_colors=mesh.rgb,
                lod="off",
                cast_shadow=False,
                receive_shadow=False,
            )
            self._batches.append((index, handle))
        self._threads = [
            scene.add_line_segments(
                f"/workcell/thread{n}",
                self._segments(data.flexvert_xpos[v0 : v0 + nv]),
                colors=THREAD_RGB,
                thickness=THREAD_THICKNESS_PX,
                thickness_units="screen",
            )
            for n, (_, v0, nv) in enumerate(layout.thread_vertices)
        ]
        self._trail_points: dict[str, deque[np.ndarray]] = {}
        self._trails: dict[str, viser.LineSegmentsHandle] = {}
        self._scene = scene

    @staticmethod
    def _segments(points: np.ndarray) -> np.ndarray:
        """(K-1, 2, 3) segments joining consecutive points (K, 3)."""
        p = np.asarray(points, dtype=np.float32)
        return np.stack([p[:-1], p[1:]], axis=1)

    @property
    def node_count(self) -> int:
        """Scene nodes updated per frame (batched meshes, threads, trails)."""
        return len(self._batches) + len(self._threads) + len(self._trails)

    def draw(self, frame: Frame) -> None:
        """Move everything to `frame` (call inside `server.atomic()`)."""
        wxyz = mats_to_wxyz(frame.geom_mat)
        for index, handle in self._batches:
            handle.batched_positions = frame.geom_pos[index]
            handle.batched_wxyzs = wxyz[index]
        for line, points in zip(self._threads, frame.threads, strict=True):
            line.points = self._segments(points)
        for arm, readout in frame.arms.items():
            self._draw_trail(arm, readout.tip_m)

    def clear_trails(self) -> None:
        for points in self._trail_points.values():
            points.clear()

    def _draw_trail(self, arm: str, tip_m: np.ndarray) -> None:
        points = self._trail_points.setdefault(arm, deque(maxlen=TRAIL_POINTS))
        if points and np.linalg.norm(points[-1] - tip_m) < 2e-4:
            return  # resting tip: nothing new to draw
        points.append(np.array(tip_m, dtype=np.float32))
        if len(points) < 2:
            return
        segments = self._segments(np.array(points))
        if arm not in self._trails:
            self._trails[arm] = self._scene.add_line_segments(
                f"/workcell/trail/{arm}",
                segments,
                colors=TRAIL_RGB.get(arm, (200, 200, 200)),
                thickness=TRAIL_THICKNESS_PX,
                thickness_units="screen",
            )
        else:
            self._trails[arm].points = segments

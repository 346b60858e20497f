"""The operator's two gizmos (the styluses as the page shows them): created in the operator's
page only, read by the physics thread, put back by the app when an input was refused."""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import viser

from workcell.model import ARMS

GIZMO_SCALE_M = 0.03  # length of the gizmo arrows, metres


class OperatorGizmos:
    """At most one page's pair of transform controls, thread-safe.

    Args:
        pose_of: arm -> the stylus pose in use (position (3,) m world, wxyz), where a new
            gizmo appears so that handing over control moves nothing.
    """

    def __init__(self, pose_of: Callable[[str], tuple[np.ndarray, np.ndarray]]) -> None:
        self._pose_of = pose_of
        self._lock = threading.Lock()
        self._handles: dict[str, viser.TransformControlsHandle] = {}

    def give(self, client: viser.ClientHandle) -> None:
        """Put the gizmos in `client`'s page (removing them from any other)."""
        with self._lock:
            for handle in self._handles.values():
                handle.remove()
            self._handles = {}
            for arm in ARMS:
                position, wxyz = self._pose_of(arm)
                self._handles[arm] = client.scene.add_transform_controls(
                    f"/stylus/{arm}",
                    scale=GIZMO_SCALE_M,
                    position=position,
                    wxyz=wxyz,
                    depth_test=False,  # seen through the instruments
                )

    def take_back(self, *, page_gone: bool = False) -> None:
        """Remove the gizmos (just forget them when their page is gone)."""
        with self._lock:
            if not page_gone:
                for handle in self._handles.values():
                    handle.remove()
            self._handles = {}

    def get(self, arm: str) -> viser.TransformControlsHandle | None:
        with self._lock:
            return self._handles.get(arm)

    def pose(self, arm: str) -> tuple[np.ndarray, np.ndarray] | None:
        """The gizmo's pose now (position (3,) m world, wxyz), or None without an operator."""
        handle = self.get(arm)
        if handle is None:
            return None
        return np.array(handle.position, dtype=float), np.array(handle.wxyz, dtype=float)

    def put(self, arm: str, position: np.ndarray, wxyz: np.ndarray) -> None:
        """Move a gizmo (e.g. back to the pose in use after a refused input)."""
        handle = self.get(arm)
        if handle is not None:
            handle.position, handle.wxyz = position, wxyz

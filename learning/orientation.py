"""Orientation curves ORI(a, b, c) from quaternion samples.

The 3-vector is the rotation vector (axis times angle, radians) of each orientation relative to
the first one, q0^-1 q(t). Quaternion signs are made continuous first (q and -q are the same
rotation), and the angle is taken in [0, 2 pi] rather than folded into [0, pi], so the curve is
continuous for relative rotations up to 2 pi about a slowly varying axis; Euler angles would add
gimbal-lock jumps.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from learning.exceptions import TrajectoryError


def continuous_quaternions(wxyz: npt.ArrayLike) -> np.ndarray:
    """(N, 4) unit quaternions with signs flipped so consecutive ones have a dot product >= 0."""
    q = np.asarray(wxyz, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 4 or q.shape[0] < 1:
        raise TrajectoryError(f"quaternions must be (N, 4) wxyz, got shape {q.shape}")
    norms = np.linalg.norm(q, axis=1)
    if not np.all(np.isfinite(norms)) or np.any(norms < 1e-9):
        raise TrajectoryError("quaternions must be finite and non-zero")
    q = q / norms[:, None]
    flips = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0])
    sign = np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)
    return q * sign[:, None]


def rotation_vectors(wxyz: npt.ArrayLike) -> np.ndarray:
    """Rotation vectors of q0^-1 q(t), radians.

    Args:
        wxyz: (N, 4) quaternions, world from tool (any consistent convention).

    Returns:
        (N, 3) axis * angle of each orientation relative to the first, radians.
    """
    q = continuous_quaternions(wxyz)
    w0, v0 = q[0, 0], -q[0, 1:]  # conjugate of the first
    w, v = q[:, 0], q[:, 1:]
    rel_w = w0 * w - v @ v0
    rel_v = w0 * v + w[:, None] * v0[None, :] + np.cross(v0[None, :], v)
    sin_half = np.linalg.norm(rel_v, axis=1)
    angle = 2.0 * np.arctan2(sin_half, rel_w)  # in [0, 2 pi]: relative quaternions stay continuous
    scale = np.where(sin_half > 1e-12, angle / np.maximum(sin_half, 1e-300), 2.0)
    return rel_v * scale[:, None]

"""Measuring how far the thread winds around an instrument's jaws (the paper's key subtask)."""

from __future__ import annotations

import numpy as np

from workcell.exact import arctan2, dot, norm, wrap_angle

WINDING_RADIUS = 0.005  # m: thread nodes farther from the jaw axis do not count as wound
WINDING_MARGIN = 0.003  # m: axial slack beyond the jaws within which nodes still count


def winding_turns(
    nodes: np.ndarray,
    axis_point: np.ndarray,
    axis_direction: np.ndarray,
    *,
    axial_range: tuple[float, float],
    radius: float = WINDING_RADIUS,
) -> float:
    """Signed number of turns the polyline `nodes` makes around a line segment.

    The thread is taken node by node, anchor to free end; each consecutive pair of nodes that
    both lie within `radius` of the axis and within `axial_range` (metres along the axis from
    `axis_point`, widened by WINDING_MARGIN) adds the angle it sweeps around the axis. A thread
    that merely passes by sweeps less than half a turn; each full loop adds one.

    Args:
        nodes: (N, 3) thread node positions, metres, world frame.
        axis_point: (3,) a point on the jaw axis (e.g. the jaw pivot), metres.
        axis_direction: (3,) direction of the jaw axis (toward the jaw ends).
        axial_range: (lo, hi) metres along the axis where the jaws are.
        radius: metres from the axis within which a node counts as near the jaws.

    Returns:
        Turns, positive counter-clockwise about `axis_direction`.
    """
    axis = np.asarray(axis_direction, dtype=float)
    axis = axis / norm(axis)
    rel = np.asarray(nodes, dtype=float) - np.asarray(axis_point, dtype=float)
    along = dot(rel, axis)
    radial = rel - along[:, None] * axis
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    if norm(e1) < 0.1:
        e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= norm(e1)
    e2 = np.cross(axis, e1)
    angle = arctan2(dot(radial, e2), dot(radial, e1))
    lo, hi = axial_range
    near = (
        (norm(radial, axis=1) < radius)
        & (along > lo - WINDING_MARGIN)
        & (along < hi + WINDING_MARGIN)
    )
    both = near[:-1] & near[1:]
    sweep = wrap_angle(angle[1:] - angle[:-1])  # by whole turns, to [-pi, pi]
    return float(np.sum(sweep[both]) / (2 * np.pi))

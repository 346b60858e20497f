"""Segment descriptions in the canonical frame, distances and primitive statistics."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import legendre
from scipy.spatial.transform import Rotation

from learning.primitives import (
    PRIOR_SPREAD,
    THRESHOLD_INIT,
    Primitive,
    PrimitiveError,
    canonical_frame,
    curve_distance,
    describe_segment,
    pooled_spread,
)


def arc(n: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t (s), positions (m), wxyz quaternions and forces (N) of a lifting half circle."""
    u = np.linspace(0.0, 1.0, n)
    a = np.pi * u
    pos = np.column_stack([0.02 * (1 - np.cos(a)), 0.02 * np.sin(a), 0.01 * u])
    rot = Rotation.from_rotvec(np.outer(u, [0.0, 0.3, 0.6]))
    quat = np.roll(rot.as_quat(), 1, axis=1)
    force = np.column_stack([np.sin(a), 0.0 * u, 0.5 * u])
    return u * 1.2, pos, quat, force


def test_description_is_invariant_to_the_world_pose() -> None:
    t, pos, quat, force = arc()
    world = Rotation.from_euler("zyx", [0.7, -1.1, 2.3])
    moved_quat = np.roll((world * Rotation.from_quat(np.roll(quat, -1, axis=1))).as_quat(), 1, 1)
    a = describe_segment(t, pos, quat, force, (False, True))
    b = describe_segment(
        t + 5.0, world.apply(pos) + [0.3, -0.2, 1.0], moved_quat, world.apply(force), (False, True)
    )
    for k in ("pos", "ori", "force"):
        np.testing.assert_allclose(getattr(a, k), getattr(b, k), atol=1e-9)
    assert curve_distance(a, b) < 1e-8


def test_canonical_axes_follow_the_path() -> None:
    _, pos, _, _ = arc()
    c, axes = canonical_frame(pos)
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(axes) == pytest.approx(1.0, abs=1e-12)
    proj = (pos - c) @ axes[0]
    assert proj[-1] > proj[0]  # first axis from start to end
    _, rev = canonical_frame(pos[::-1])
    np.testing.assert_allclose(rev[0], -axes[0], atol=1e-9)


def test_gripper_disagreement_and_duration_ratio_rule_out_a_match() -> None:
    t, pos, quat, force = arc()
    a = describe_segment(t, pos, quat, force, (False, True))
    assert curve_distance(a, describe_segment(t, pos, quat, force, (True, True))) == np.inf
    assert curve_distance(a, describe_segment(t * 2.5, pos, quat, force, (False, True))) == np.inf
    slower = curve_distance(a, describe_segment(t * 1.5, pos, quat, force, (False, True)))
    assert slower == pytest.approx(0.5 * np.log(1.5), abs=1e-9)  # only the duration term


def test_different_shapes_are_far_apart() -> None:
    t, pos, quat, force = arc()
    u = np.linspace(0.0, 1.0, len(t))
    line = np.column_stack([0.04 * u, 0.015 * np.sin(2 * np.pi * u), 0.0 * u])
    a = describe_segment(t, pos, quat, force, (False, False))
    b = describe_segment(t, line, quat, force, (False, False))
    assert curve_distance(a, b) > THRESHOLD_INIT  # a new primitive next to a one-instance one


def test_primitive_mean_ranges_threshold_and_legendre_fit() -> None:
    rng = np.random.default_rng(3)
    t, pos, quat, force = arc()
    segs = [
        describe_segment(
            t * s, pos * s + rng.normal(0, 2e-4, pos.shape), quat, force, (False, False)
        )
        for s in (0.9, 1.0, 1.1)
    ]
    p = Primitive(1, [segs[0]], ["reach"])
    assert p.threshold() == THRESHOLD_INIT
    for s in segs[1:]:
        p.add(s, "reach")
    assert p.skills == {"reach": 3}
    lo, hi = p.ranges()["duration_s"]
    assert (lo, hi) == pytest.approx((1.08, 1.32), abs=1e-9)
    assert 0.15 <= p.threshold() < THRESHOLD_INIT  # tight instances, tighter threshold
    coef = p.legendre()
    u = np.linspace(-1.0, 1.0, p.mean().pos.shape[0])
    fit = np.column_stack([legendre.legval(u, coef["pos"][:, k]) for k in range(3)])
    # m: the 2e-4 m noise of the instances dominates; a degree-7 series follows the arc itself
    assert np.max(np.abs(fit - p.mean().pos)) < 5e-4


def test_a_primitive_seen_once_takes_its_librarys_spread() -> None:
    """The prior spread is the RMS instance-to-mean distance of the library's primitives seen
    three times or more: widely spread primitives widen a new one's threshold; tight ones do
    not tighten it below the default prior."""
    t, pos, quat, force = arc()
    # the same arc, smaller and faster or larger and slower
    slow = [describe_segment(t * s, pos * s, quat, force, (False, False)) for s in (0.7, 1.0, 1.4)]
    wide = Primitive(1, [slow[0]], ["reach"])
    for s in slow[1:]:
        wide.add(s, "reach")
    d = wide.spread()
    seen_once = Primitive(2, [describe_segment(t, pos[::-1], quat, force, (False, False))], ["x"])
    assert pooled_spread([wide, seen_once]) == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-12)
    assert pooled_spread([wide, seen_once]) > PRIOR_SPREAD
    assert pooled_spread([seen_once]) == PRIOR_SPREAD  # no primitive seen three times
    spread = 0.4  # a library of servoed knot steps measured 0.30-0.43
    assert seen_once.threshold(spread) == pytest.approx(2.5 * spread * np.sqrt(2 / 3))
    assert seen_once.threshold(spread) > seen_once.threshold() == THRESHOLD_INIT


def test_short_segment_is_refused() -> None:
    with pytest.raises(PrimitiveError, match="4 increasing"):
        describe_segment(
            [0.0, 0.1], np.zeros((2, 3)), np.ones((2, 4)), np.zeros((2, 3)), (False, False)
        )

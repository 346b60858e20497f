"""Causal features: the streaming computation equals the batch one, and the values mean what
their names say."""

from __future__ import annotations

import numpy as np

from learning.hmm.features import (
    FEATURE_NAMES,
    OBS_STEP,
    SAMPLE_DT_S,
    CausalFeatures,
    arm_observations,
    sample_features,
    standardize,
)


def _helix(n: int, radius: float = 0.01, pitch: float = 0.004, turns: float = 2.0):
    t = np.arange(n) * SAMPLE_DT_S
    phi = 2 * np.pi * turns * t / t[-1]
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), pitch * phi / (2 * np.pi)])
    rng = np.random.default_rng(3)
    force = np.column_stack([np.zeros(n), np.zeros(n), 2.0 + 0.1 * rng.standard_normal(n)])
    grip = np.where(t > t[-1] / 2, 0.0, 0.8)
    half = 0.5 * phi  # the tool turns about z at half the helix's rate
    quat = np.column_stack([np.cos(half / 2), np.zeros(n), np.zeros(n), np.sin(half / 2)])
    return t, pos, quat, force, grip


def test_streaming_features_equal_batch_features():
    t, pos, quat, force, grip = _helix(2003)
    batch = arm_observations(t, pos, quat, force, grip)
    f = CausalFeatures()
    stream = [
        o for k in range(len(t)) if (o := f.push(pos[k], quat[k], force[k], grip[k])) is not None
    ]
    assert len(stream) == len(batch.t) == 2003 // OBS_STEP
    np.testing.assert_allclose(np.array(stream), batch.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(batch.t, t[OBS_STEP - 1 :: OBS_STEP][: len(batch.t)])


def test_helix_curvature_and_speed_match_closed_form():
    n = 5000
    t, pos, quat, force, grip = _helix(n)
    x = sample_features(pos, quat, force, grip)
    # helix of radius r and pitch b / 2 pi: curvature r / (r^2 + c^2), c = pitch / 2 pi
    r, c = 0.01, 0.004 / (2 * np.pi)
    kappa = r / (r**2 + c**2)
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1).mean() / SAMPLE_DT_S
    mid = slice(n // 4, 3 * n // 4)  # away from the filters' start-up
    got_speed = np.exp(x[mid, FEATURE_NAMES.index("log_speed")]) - 0.005
    np.testing.assert_allclose(np.median(got_speed), speed, rtol=0.01)
    v0 = 0.005
    expected = np.log1p(kappa * speed**3 / (speed**2 + v0**2) ** 1.5 / 100.0)
    got = np.median(x[mid, FEATURE_NAMES.index("log_curvature")])
    np.testing.assert_allclose(got, expected, rtol=0.05)
    omega = 0.5 * 2 * np.pi * 2.0 / t[-1]  # rad/s of the tool's turn
    got_w = np.exp(np.median(x[mid, FEATURE_NAMES.index("log_angular_speed")])) - 0.05
    np.testing.assert_allclose(got_w, omega, rtol=0.01)


def test_still_arm_has_floor_speed_and_no_turns():
    n = 500
    pos = np.tile([0.01, 0.02, 0.03], (n, 1))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    x = sample_features(pos, quat, np.zeros((n, 3)), np.full(n, 0.5))
    np.testing.assert_allclose(x[:, 0], np.log(0.005))
    assert np.all(x[:, FEATURE_NAMES.index("chain_turns")] == 0.0)
    np.testing.assert_allclose(x[:, FEATURE_NAMES.index("log_angular_speed")], np.log(0.05))
    assert np.all(np.isfinite(standardize(x)))


def test_tool_tilt_is_the_angle_from_straight_down_whatever_the_heading():
    n = 1000
    beta = np.linspace(0.0, 1.2, n)  # rad from straight down
    gamma = np.linspace(0.0, 7.0, n)  # heading about the vertical, rad
    down = np.pi - beta  # about x: pi turns the tool axis straight down
    qx = np.column_stack([np.cos(down / 2), np.sin(down / 2), np.zeros(n), np.zeros(n)])
    qz = np.column_stack([np.cos(gamma / 2), np.zeros(n), np.zeros(n), np.sin(gamma / 2)])
    w1, v1 = qz[:, :1], qz[:, 1:]  # q = qz * qx (Hamilton product)
    w2, v2 = qx[:, :1], qx[:, 1:]
    quat = np.column_stack(
        [w1 * w2 - np.sum(v1 * v2, 1, keepdims=True), w1 * v2 + w2 * v1 + np.cross(v1, v2)]
    )
    quat *= 3.0  # any norm
    col = FEATURE_NAMES.index("tool_tilt_rad")
    zeros = np.zeros((n, 3))
    x = sample_features(zeros, quat, zeros, np.zeros(n))
    np.testing.assert_allclose(x[:, col], beta, atol=1e-6)
    f = CausalFeatures()
    stream = [o for k in range(n) if (o := f.push(zeros[k], quat[k], zeros[k], 0.0)) is not None]
    blocks = standardize(x[: len(stream) * OBS_STEP].reshape(len(stream), OBS_STEP, -1).mean(1))
    np.testing.assert_allclose(np.array(stream)[:, col], blocks[:, col], atol=1e-9)

"""Closed-form RCM kinematics against MuJoCo's own forward kinematics."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from workcell.kinematics import forward, inverse
from workcell.model import ARMS
from workcell.workcell import Workcell


def test_forward_and_inverse_match_mujoco_for_random_joints(workcell: Workcell) -> None:
    rng = np.random.default_rng(3)
    model, data = workcell.model, workcell.data
    for arm in ARMS:
        ix, geom = workcell.arms[arm], workcell.geometry[arm]
        for _ in range(20):
            q = rng.uniform(0.8 * ix.joint_ranges[:, 0], 0.8 * ix.joint_ranges[:, 1])
            q[2] = rng.uniform(0.06, 0.18)
            data.qpos[ix.qpos] = q
            mujoco.mj_kinematics(model, data)
            pos, rot = forward(geom, q)
            np.testing.assert_allclose(pos, data.site_xpos[ix.tip_site], atol=1e-12)
            np.testing.assert_allclose(rot, data.site_xmat[ix.tip_site].reshape(3, 3), atol=1e-12)
            result = inverse(geom, pos, rot, previous_roll=q[3])
            assert not result.limited
            np.testing.assert_allclose(result.joints, q, atol=1e-9)


def test_unreachable_target_is_clamped_and_reported(workcell: Workcell) -> None:
    geom = workcell.geometry["left"]
    far_away = geom.trocar + geom.base_rotation[:, 2] * 0.5  # insertion limit is 0.20 m
    result = inverse(geom, far_away, geom.base_rotation)
    assert result.limited and 2 in result.limited_joints
    assert result.joints[2] <= geom.joint_ranges[2, 1]


def test_roll_takes_the_branch_nearest_the_previous_roll(workcell: Workcell) -> None:
    geom = workcell.geometry["right"]
    q = np.array([0.1, -0.1, 0.12, -2.0, 0.1, 0.0])
    pos, rot = forward(geom, q)
    result = inverse(geom, pos, rot, previous_roll=-2.0 + 2 * np.pi - 0.3)
    assert not result.limited
    assert result.joints[3] == pytest.approx(-2.0 + 2 * np.pi, abs=1e-9)  # same pose, +1 turn

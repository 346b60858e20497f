"""Teleoperation mapping: scaling, clutching, workspace clamping, and its inverse."""

from __future__ import annotations

import numpy as np
import pytest

from workcell.phantom import PhantomSample
from workcell.teleop import ArmTeleop, TeleopSettings, device_pose_for_tip
from workcell.workcell import quat_to_mat

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
HOME = np.array([0.0, 0.0, 0.02])


def _teleop(scale: float = 0.4) -> ArmTeleop:
    return ArmTeleop(TeleopSettings(scale=scale), HOME.copy(), np.eye(3))


def _sample(
    pos: list[float], *, clutch: bool = False, quat: np.ndarray = IDENTITY
) -> PhantomSample:
    return PhantomSample(np.array(pos, dtype=float), quat, clutch=clutch)


def test_stylus_motion_is_scaled_and_mapped_to_world_axes() -> None:
    teleop = _teleop(scale=0.4)
    teleop.update(_sample([0.1, 0.2, 0.3]))  # engages here
    # device x right, y up, z toward the operator -> world x, z, -y
    command = teleop.update(_sample([0.1 + 0.02, 0.2 + 0.01, 0.3 + 0.03]))
    np.testing.assert_allclose(command.position - HOME, 0.4 * np.array([0.02, -0.03, 0.01]))
    assert not command.workspace_clamped


def test_clutch_freezes_the_tip_and_recentres_the_stylus() -> None:
    teleop = _teleop(scale=1.0)
    teleop.update(_sample([0.0, 0.0, 0.0]))
    moved = teleop.update(_sample([0.01, 0.0, 0.0])).position
    held = teleop.update(_sample([0.05, 0.0, 0.0], clutch=True)).position
    np.testing.assert_array_equal(held, moved)
    teleop.update(_sample([-0.03, 0.0, 0.0]))  # released far away: re-anchors, no jump
    after = teleop.update(_sample([-0.02, 0.0, 0.0])).position
    np.testing.assert_allclose(after, moved + [0.01, 0.0, 0.0])


def test_targets_outside_the_workspace_are_clamped_and_reported() -> None:
    teleop = _teleop(scale=1.0)
    teleop.update(_sample([0.0, 0.0, 0.0]))
    command = teleop.update(_sample([0.0, -0.5, 0.0]))  # 0.5 m down, into the table
    assert command.workspace_clamped
    assert command.position[2] == pytest.approx(TeleopSettings().workspace_min[2])


def test_stylus_rotation_turns_the_tip_by_the_same_world_rotation() -> None:
    teleop = _teleop()
    teleop.update(_sample([0.0, 0.0, 0.0]))
    half = np.sqrt(0.5)
    about_device_y = np.array([half, 0.0, half, 0.0])  # 90 degrees about device y = world z
    command = teleop.update(_sample([0.0, 0.0, 0.0], quat=about_device_y))
    expected = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(quat_to_mat(command.quat), expected, atol=1e-12)


def test_device_pose_for_tip_inverts_the_mapping() -> None:
    settings = TeleopSettings(scale=0.4)
    rng = np.random.default_rng(1)
    anchor = (HOME.copy(), np.eye(3))
    teleop = ArmTeleop(settings, HOME.copy(), np.eye(3))
    teleop.update(_sample([0.0, 0.0, 0.0]))
    for _ in range(10):
        tip = HOME + rng.uniform(-0.02, 0.02, 3)
        axis = rng.standard_normal(3)
        angle = rng.uniform(0, 1.0)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        k /= np.linalg.norm(axis)
        rot = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
        dev_pos, dev_rot = device_pose_for_tip(settings, anchor, (tip, rot))
        from workcell.workcell import mat_to_quat

        command = teleop.update(PhantomSample(dev_pos, mat_to_quat(dev_rot)))
        np.testing.assert_allclose(command.position, tip, atol=1e-12)
        np.testing.assert_allclose(quat_to_mat(command.quat), rot, atol=1e-9)


def test_state_vector_round_trip_is_exact() -> None:
    teleop = _teleop()
    teleop.update(_sample([0.01, 0.02, 0.0]))
    teleop.update(_sample([0.02, 0.0, 0.01]))
    other = _teleop()
    other.set_state_vector(teleop.state_vector())
    next_sample = _sample([0.03, 0.01, 0.0])
    np.testing.assert_array_equal(
        other.update(next_sample).position, teleop.update(next_sample).position
    )

"""The runtime: targets, readings, forks and their determinism, bad targets."""

from __future__ import annotations

import numpy as np
import pytest

from workcell.exceptions import InputError
from workcell.model import ARMS
from workcell.workcell import FORCE_HZ, Workcell

HOME_LEFT = np.array([-0.0185, -0.002, 0.018])  # m, near the left home tip position
DOWN = np.array([0.0, 1.0, 0.0, 0.0])


def _drive(wc: Workcell, steps: int, *, phase: float = 0.0) -> np.ndarray:
    """Move the left tip on a small circle; returns the left tip path, (steps, 3) metres.

    The targets depend only on the time, never on readings, so equal states must give equal
    paths.
    """
    home, quat = HOME_LEFT, DOWN
    path = []
    for _ in range(steps):
        a = phase + 2 * np.pi * wc.time
        wc.set_target(
            "left", home + 0.01 * np.array([np.cos(a) - 1, np.sin(a), 0]), quat, grip_closed=False
        )
        wc.step()
        path.append(wc.tip_pose("left")[0])
    return np.array(path)


def test_tip_follows_target_within_a_millimetre(workcell: Workcell) -> None:
    home, quat = workcell.tip_pose("right")
    target = home + np.array([0.01, -0.005, -0.004])
    workcell.set_target("right", target, quat, grip_closed=False)
    workcell.step(400)
    assert np.linalg.norm(workcell.tip_pose("right")[0] - target) < 1e-3


def test_free_instruments_read_no_force(workcell: Workcell) -> None:
    workcell.step(300)
    for arm in ARMS:
        assert np.linalg.norm(workcell.tip_force(arm)) < 0.01  # newtons: weight is removed


def test_force_is_sampled_at_750_hz(workcell: Workcell) -> None:
    changes = 0
    previous = workcell.tip_force("left")
    home, quat = workcell.tip_pose("left")
    for k in range(300):  # a moving instrument: every new sample differs from the last
        workcell.set_target("left", home + [0.0, 0.0, -0.00002 * k], quat, grip_closed=False)
        workcell.step()
        current = workcell.tip_force("left")
        changes += int(not np.array_equal(current, previous))
        previous = current
    assert changes == pytest.approx(0.3 * FORCE_HZ, abs=2)


def test_tissue_distance_shrinks_as_tip_descends(workcell: Workcell) -> None:
    before = workcell.tissue_distance("left")
    home, quat = workcell.tip_pose("left")
    workcell.set_target("left", home - [0.0, 0.0, 0.008], quat, grip_closed=False)
    workcell.step(400)
    after = workcell.tissue_distance("left")
    assert 0.0 < after < before - 0.006


def test_fork_is_independent_of_the_original(workcell: Workcell) -> None:
    workcell.step(50)
    qpos_before = workcell.data.qpos.copy()
    twin = workcell.fork()
    _drive(twin, 200)
    np.testing.assert_array_equal(workcell.data.qpos, qpos_before)
    assert twin.time == pytest.approx(workcell.time + 0.2)


def test_same_inputs_from_same_state_are_bitwise_identical(workcell: Workcell) -> None:
    _drive(workcell, 100)
    a, b = workcell.fork(), workcell.fork()
    path_a, path_b = _drive(a, 300), _drive(b, 300)
    np.testing.assert_array_equal(path_a, path_b)
    np.testing.assert_array_equal(a.get_state(), b.get_state())
    np.testing.assert_array_equal(a.controller_state(), b.controller_state())
    path_original = _drive(workcell, 300)  # and the original continues the same way
    np.testing.assert_array_equal(path_original, path_a)


def test_restoring_a_snapshot_reproduces_the_future(workcell: Workcell) -> None:
    _drive(workcell, 120)
    state, controller = workcell.get_state(), workcell.controller_state()
    future = _drive(workcell, 200)
    other = Workcell(model=workcell.model)
    other.set_state(state, controller)
    np.testing.assert_array_equal(_drive(other, 200), future)


@pytest.mark.parametrize(
    ("pos", "quat", "match"),
    [
        ([np.nan, 0, 0.02], [1, 0, 0, 0], "not finite"),
        ([0, 0, 0.02], [np.inf, 0, 0, 0], "not finite"),
        ([0, 0, 0.02], [0, 0, 0, 0], "zero length"),
        ([0, 0], [1, 0, 0, 0], "position"),
    ],
)
def test_bad_target_is_refused_and_changes_nothing(
    workcell: Workcell, pos: list[float], quat: list[float], match: str
) -> None:
    ctrl = workcell.data.ctrl.copy()
    with pytest.raises(InputError, match=match):
        workcell.set_target("left", pos, quat, grip_closed=False)
    np.testing.assert_array_equal(workcell.data.ctrl, ctrl)
    workcell.step(10)
    assert np.all(np.isfinite(workcell.data.qpos))


def test_unknown_arm_is_named(workcell: Workcell) -> None:
    with pytest.raises(InputError, match="middle"):
        workcell.set_target("middle", [0, 0, 0.02], [1, 0, 0, 0], grip_closed=False)


def test_far_target_is_clamped_at_joint_limits_without_exploding(workcell: Workcell) -> None:
    _, quat = workcell.tip_pose("left")
    result = workcell.set_target("left", [0.5, 0.5, -0.3], quat, grip_closed=False)
    assert result.limited
    workcell.step(500)
    assert np.all(np.isfinite(workcell.data.qpos))
    q = workcell.joint_positions("left")
    ranges = workcell.arms["left"].joint_ranges
    assert np.all(q >= ranges[:, 0] - 0.02) and np.all(q <= ranges[:, 1] + 0.02)

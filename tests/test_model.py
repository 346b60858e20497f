"""The MJCF scene: it compiles, is named as the runtime expects, and steps cleanly."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from workcell.exceptions import ModelLoadError
from workcell.model import ARMS, default_scene_path, load_model
from workcell.thread_mjcf import ThreadParameters, node_positions, thread_mjcf


def test_committed_thread_file_matches_generator() -> None:
    committed = (default_scene_path().parent / "thread.xml").read_text()
    assert committed == thread_mjcf(ThreadParameters()), "run `python -m workcell.thread_mjcf`"


def test_thread_dimensions_are_those_of_a_suture(scene_model: mujoco.MjModel) -> None:
    params = ThreadParameters()
    nodes = node_positions(params)
    length = np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum()
    assert length == pytest.approx(0.15, rel=1e-9)
    bead = scene_model.geom("thread/bead1")
    assert 2 * bead.size[0] < 0.001  # under 1 mm across
    assert params.segment_length <= 0.0025  # the notes: coarser chains pass through jaws


def test_instruments_have_realistic_sizes(scene_model: mujoco.MjModel) -> None:
    for arm in ARMS:
        shaft = scene_model.geom(f"{arm}/shaft")
        assert 2 * shaft.size[0] == pytest.approx(0.005)  # 5 mm shaft
        jaw = scene_model.geom(f"{arm}/jaw_upper")
        assert 2 * jaw.size[2] == pytest.approx(0.010)  # 10 mm jaws


def test_scene_steps_one_second_under_control_noise_without_warnings(
    scene_model: mujoco.MjModel,
) -> None:
    data = mujoco.MjData(scene_model)
    mujoco.mj_resetDataKeyframe(scene_model, data, scene_model.key("home").id)
    rng = np.random.default_rng(0)
    lo, hi = scene_model.actuator_ctrlrange.T
    home = data.ctrl.copy()
    for step in range(1000):
        if step % 10 == 0:  # new noisy targets every 10 ms, 5 % of each range around home
            data.ctrl[:] = np.clip(home + 0.05 * (hi - lo) * rng.standard_normal(len(lo)), lo, hi)
        mujoco.mj_step(scene_model, data)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_malformed_model_gives_error_naming_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body><geom type='sphere'/></body>")
    with pytest.raises(ModelLoadError, match="broken.xml"):
        load_model(bad)


def test_model_without_instruments_is_refused(tmp_path: Path) -> None:
    other = tmp_path / "other.xml"
    other.write_text("<mujoco><worldbody><geom type='plane' size='1 1 1'/></worldbody></mujoco>")
    with pytest.raises(ModelLoadError, match="left/rcm_yaw_joint"):
        load_model(other)


def test_missing_model_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ModelLoadError, match="nowhere.xml"):
        load_model(tmp_path / "nowhere.xml")

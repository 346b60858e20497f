"""Window features and the one-arm low-level pipeline on synthetic trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from learning.chaincode import fit_lattice
from learning.exceptions import TrajectoryError
from learning.features import FEATURE_NAMES, window_features
from learning.pipeline import arm_low_level

RATE = 200.0  # Hz: not the workcell's rate on purpose


def _helix(duration_s: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, duration_s, 1.0 / RATE)
    a, b, w = 0.02, 0.004, 2.0  # m, m, rad/s
    pos = np.column_stack([a * np.cos(w * t), a * np.sin(w * t), b * w * t])
    return t, pos


def test_window_features_match_a_helix_at_constant_speed() -> None:
    t, pos = _helix()
    n = len(t)
    force = np.column_stack([np.zeros(n), np.zeros(n), 0.5 + 0.1 * t])  # N, ramp of 0.1 N/s
    kappa = np.full(n, 0.02 / (0.02**2 + 0.004**2))
    tau = np.full(n, -0.004 / (0.02**2 + 0.004**2))
    fm = window_features(
        t, pos, force, curvature=kappa, torsion=tau, lattice=fit_lattice(pos), window=100, step=50
    )
    assert fm.names == FEATURE_NAMES
    assert fm.values.shape == ((n - 100) // 50 + 1, len(FEATURE_NAMES))
    col = {name: fm.values[:, k] for k, name in enumerate(FEATURE_NAMES)}
    np.testing.assert_allclose(col["curvature_per_m"], kappa[0])
    np.testing.assert_allclose(col["abs_torsion_per_m"], -tau[0])
    speed = 2.0 * np.hypot(0.02, 0.004)
    np.testing.assert_allclose(col["speed_m_per_s"][1:-1], speed, rtol=1e-3)
    np.testing.assert_allclose(col["force_rate_n_per_s"], 0.1, rtol=1e-9)
    np.testing.assert_allclose(col["force_n"], 0.5 + 0.1 * fm.t, rtol=1e-9)
    assert np.all((col["chain_straightness"] > 0) & (col["chain_straightness"] <= 1))
    assert np.all((col["chain_eccentricity"] >= 0) & (col["chain_eccentricity"] <= 1))


def _line_features(direction: tuple[float, float, float]) -> np.ndarray:
    t = np.arange(0.0, 2.0, 1.0 / RATE)
    pos = t[:, None] * np.array(direction) + 0.001
    zeros = np.zeros(len(t))
    return window_features(
        t, pos, np.zeros((len(t), 3)), curvature=zeros, torsion=zeros, lattice=fit_lattice(pos)
    ).values


def test_straight_motion_is_straight_and_eccentric_on_the_lattice() -> None:
    along_axis = _line_features((0.05, 0.0, 0.0))
    np.testing.assert_allclose(along_axis[:, 5], 1.0, atol=1e-12)  # straightness
    np.testing.assert_allclose(along_axis[:, 7], 1.0, atol=1e-12)  # eccentricity
    np.testing.assert_allclose(along_axis[:, 6], 1 / np.sqrt(12), rtol=0.1)  # compactness
    # An oblique digital line is a staircase: straightness below 1, but far above a helix's.
    oblique = _line_features((0.05, 0.02, 0.01))
    assert np.all((oblique[:, 5] > 0.75) & (oblique[:, 5] < 1.0))
    assert np.all(oblique[:, 7] > 0.98)
    t, pos = _helix()
    zeros = np.zeros(len(t))
    helix = window_features(
        t,
        pos,
        np.zeros_like(pos),
        curvature=zeros,
        torsion=zeros,
        lattice=fit_lattice(pos),
        window=400,
    ).values
    assert np.all(helix[:, 5] < 0.5)


def test_arm_pipeline_on_a_noisy_helix_at_another_rate() -> None:
    t, pos = _helix(8.0)
    rng = np.random.default_rng(3)
    tremor = 0.0003 * np.sin(2 * np.pi * 10.0 * t)[:, None] + 1e-5 * rng.standard_normal(pos.shape)
    angle = 0.5 * t
    quat = np.column_stack([np.cos(angle / 2), np.sin(angle / 2), 0 * t, 0 * t])
    force = np.zeros_like(pos)  # never touches anything
    arm = arm_low_level(t, pos + tremor, quat, force, position_window=20, force_window=10)
    assert arm.force is None  # zero-length force curve: no representation
    assert arm.orientation is not None
    np.testing.assert_allclose(arm.orientations[50:-50, 0], angle[50:-50], atol=1e-6)
    fr = arm.position.sample_frames
    inner = slice(200, -200)
    kappa = 0.02 / (0.02**2 + 0.004**2)
    assert abs(np.median(fr.curvature[inner]) / kappa - 1) < 0.05
    assert arm.features.values.shape[1] == len(FEATURE_NAMES)
    assert np.all(np.isfinite(arm.features.values))


def test_pipeline_refuses_a_curve_that_never_moves() -> None:
    t = np.arange(0.0, 1.0, 0.01)
    still = np.ones((len(t), 3))
    quat = np.tile([1.0, 0, 0, 0], (len(t), 1))
    with pytest.raises(TrajectoryError, match="zero length"):
        arm_low_level(t, still, quat, still)

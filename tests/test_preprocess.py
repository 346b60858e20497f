"""Tremor filtering, resampling and the positive-quadrant translation."""

from __future__ import annotations

import numpy as np
import pytest

from learning.exceptions import TrajectoryError
from learning.orientation import rotation_vectors
from learning.preprocess import (
    POSITION_WINDOW,
    lowpass,
    moving_average,
    resample_arc_length,
    resample_uniform,
    to_positive_quadrant,
    window_for_rate,
)


def _tone(t: np.ndarray, y: np.ndarray, hz: float) -> tuple[float, float]:
    """(amplitude, phase rad) of the sin(2 pi hz t + phase) component, least squares."""
    basis = np.column_stack([np.sin(2 * np.pi * hz * t), np.cos(2 * np.pi * hz * t)])
    s, c = np.linalg.lstsq(basis, y, rcond=None)[0]
    return float(np.hypot(s, c)), float(np.arctan2(c, s))


def _motion_with_tremor(rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, 10.0, 1.0 / rate_hz)
    return t, np.sin(2 * np.pi * t) + 0.2 * np.sin(2 * np.pi * 10.0 * t + 0.3)


def _check_filtered(t: np.ndarray, y: np.ndarray) -> None:
    tremor_db = 20 * np.log10(_tone(t, y, 10.0)[0] / 0.2)
    amplitude, phase = _tone(t, y, 1.0)
    assert tremor_db <= -20.0
    assert amplitude >= 0.95
    assert abs(phase) < 2e-3  # rad, i.e. under 0.3 ms of lag at 1 Hz


@pytest.mark.parametrize("rate_hz", [500.0, 1000.0])
def test_moving_average_of_one_tremor_period_removes_tremor_keeps_motion(rate_hz: float) -> None:
    t, y = _motion_with_tremor(rate_hz)
    _check_filtered(t, moving_average(y, window_for_rate(rate_hz)))


def test_paper_window_meets_the_criterion_where_it_spans_one_tremor_period() -> None:
    t, y = _motion_with_tremor(2560.0)  # 256 samples = 0.1 s
    _check_filtered(t, moving_average(y, POSITION_WINDOW))


def test_paper_window_at_500_hz_attenuates_one_hertz_motion() -> None:
    """The documented limitation: 256 samples at 500 Hz is 0.51 s and keeps 62 % at 1 Hz."""
    t, y = _motion_with_tremor(500.0)
    amplitude, _ = _tone(t, moving_average(y, POSITION_WINDOW), 1.0)
    assert 0.60 < amplitude < 0.64


def test_zero_phase_lowpass_removes_tremor_keeps_motion() -> None:
    t, y = _motion_with_tremor(500.0)
    _check_filtered(t, lowpass(y, 500.0))


def test_moving_average_keeps_length_and_linear_edges() -> None:
    x = np.column_stack([np.linspace(0.0, 1.0, 300), 2.0 - 3.0 * np.linspace(0.0, 1.0, 300)])
    for window in (7, 64, 256):
        out = moving_average(x, window)
        assert out.shape == x.shape
        np.testing.assert_allclose(out, x, atol=1e-12)  # a line is not bent or shifted


def test_resample_arc_length_is_equidistant_and_skips_dwelling() -> None:
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 0, 0], [1, 2, 0]], dtype=float)
    s, out = resample_arc_length(pts, 7)
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.5, atol=1e-12)
    np.testing.assert_allclose(s, np.linspace(0, 3, 7))
    with pytest.raises(TrajectoryError, match="zero length"):
        resample_arc_length(np.ones((5, 3)), 4)


def test_resample_uniform_interpolates_irregular_times() -> None:
    t = np.array([0.0, 0.1, 0.35, 0.4, 1.0])
    x = 2.0 * t + 1.0
    grid, out = resample_uniform(t, x, 10.0)
    assert grid.shape == (11,)
    np.testing.assert_allclose(out, 2.0 * grid + 1.0, atol=1e-12)


def test_positive_quadrant_translation() -> None:
    pts = np.array([[-1.0, 2.0, -3.0], [0.5, 4.0, 1.0]])
    shifted, offset = to_positive_quadrant(pts, margin=0.5)
    np.testing.assert_allclose(shifted.min(axis=0), 0.5)
    np.testing.assert_allclose(shifted - offset, pts)


def test_rotation_vectors_are_continuous_past_pi() -> None:
    angle = np.linspace(0.0, 1.8 * np.pi, 500)  # about z, past pi
    q = np.column_stack([np.cos(angle / 2), 0 * angle, 0 * angle, np.sin(angle / 2)])
    q[::3] *= -1  # sign flips that must not matter
    rv = rotation_vectors(q)
    np.testing.assert_allclose(rv[:, 2], angle, atol=1e-9)
    np.testing.assert_allclose(rv[:, :2], 0.0, atol=1e-12)

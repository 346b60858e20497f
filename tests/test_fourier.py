"""Elliptic Fourier descriptors: reconstruction and normalization."""

from __future__ import annotations

import numpy as np

from learning.fourier import (
    elliptic_fourier,
    harmonic_magnitudes,
    normalize,
    reconstruction_error,
)

T = np.linspace(0, 2 * np.pi, 400, endpoint=False)


def _errors(vertices: np.ndarray, closed: bool, counts: tuple[int, ...]) -> list[float]:
    efd = elliptic_fourier(vertices, max(counts), closed=closed)
    return [reconstruction_error(vertices, efd, h) for h in counts]


def test_ellipse_reconstruction_error_falls_with_harmonics() -> None:
    ellipse = np.column_stack([3 * np.cos(T), np.sin(T), np.zeros_like(T)])
    errors = _errors(ellipse, True, (1, 3, 5, 9, 17))
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] < 0.002 * 3  # of the semi-major axis
    # The chain-coded ellipse (voxels on a 30-cell lattice) converges to the staircase.
    voxels = np.floor(ellipse * 5 + 15)
    coded = _errors(voxels, True, (1, 2, 4, 8, 16))
    assert all(b <= a + 1e-12 for a, b in zip(coded, coded[1:], strict=False))
    assert coded[-1] < 0.5  # voxel edges


def test_closed_3d_curve_reconstruction_error_falls_with_harmonics() -> None:
    curve = np.column_stack([np.cos(T) + 0.3 * np.cos(3 * T), np.sin(T), 0.5 * np.sin(2 * T)])
    errors = _errors(curve, True, (1, 2, 4, 8, 16))
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] < 1e-3


def test_open_curve_retraced_has_only_cosines_and_converges() -> None:
    curve = np.column_stack([T, np.sin(T), 0.2 * T**2])
    efd = elliptic_fourier(curve, 16, closed=False)
    assert np.max(np.abs(efd.b)) < 1e-12
    errors = [reconstruction_error(curve, efd, h) for h in (1, 2, 4, 8, 16)]
    assert all(b <= a for a, b in zip(errors, errors[1:], strict=False))
    assert errors[-1] < 0.01 * np.ptp(curve[:, 2])


def test_normalization_removes_translation_scale_and_starting_point() -> None:
    curve = np.column_stack([np.cos(T) + 0.3 * np.cos(3 * T), 2 * np.sin(T), 0.5 * np.sin(2 * T)])
    ref = normalize(elliptic_fourier(curve, 12))
    moved = np.roll(curve, 137, axis=0) * 2.5 + np.array([4.0, -1.0, 9.0])
    other = normalize(elliptic_fourier(moved, 12))
    np.testing.assert_allclose(other.a, ref.a, atol=1e-9)
    np.testing.assert_allclose(other.b, ref.b, atol=1e-9)
    assert np.isclose(np.linalg.norm(ref.a[0]), 1.0)


def test_harmonic_magnitudes_are_rotation_invariant() -> None:
    curve = np.column_stack([np.cos(T) + 0.3 * np.cos(3 * T), np.sin(T), 0.5 * np.sin(2 * T)])
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array(
        [[1, 0, 0], [0, c, s], [0, -s, c]]
    )
    a = harmonic_magnitudes(normalize(elliptic_fourier(curve, 10)))
    b = harmonic_magnitudes(normalize(elliptic_fourier(curve @ rot.T, 10)))
    np.testing.assert_allclose(a, b, atol=1e-12)

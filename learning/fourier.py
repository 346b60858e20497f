"""Elliptic Fourier descriptors (Kuhl and Giardina, 1982) of 3D polylines such as chain codes.

A closed polyline of total length T is the periodic curve p(t), t in [0, T), and
p(t) = A0 + sum_n a_n cos(2 pi n t / T) + b_n sin(2 pi n t / T) with 3-vectors a_n, b_n; for a
piecewise linear curve the integrals are exact sums over the segments (Kuhl and Giardina's
formulas, applied to x, y and z alike). An open polyline is closed by retracing it back to its
start, which makes the contour even in t: its b_n vanish and its start is the curve's start.

Normalization (closed curves): translation by dropping A0; starting point by the phase shift that
puts the first harmonic at its semi-major axis (the sign of the shift chosen so that the largest
component of that axis is positive); scale by the semi-major axis length. The harmonic magnitudes
sqrt(|a_n|^2 + |b_n|^2) are also invariant under rotation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from learning.exceptions import TrajectoryError

HARMONICS = 16  # default number of harmonics


@dataclass(frozen=True)
class EllipticFourier:
    """Elliptic Fourier descriptors of a 3D polyline.

    Attributes:
        a0: (3,) mean point along the contour (zeros once normalized).
        a, b: (H, 3) cosine and sine coefficients of harmonics 1..H, unit of the points.
        period: length T of the (closed or retraced) contour, unit of the points.
        closed: False if the contour is an open curve retraced back to its start.
    """

    a0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    period: float
    closed: bool


def _contour(vertices: np.ndarray, closed: bool) -> np.ndarray:
    """Vertices of the closed contour, ending back at the first vertex."""
    if closed:
        return np.concatenate([vertices, vertices[:1]])
    return np.concatenate([vertices, vertices[-2::-1]])


def elliptic_fourier(
    vertices: npt.ArrayLike, harmonics: int = HARMONICS, *, closed: bool = True
) -> EllipticFourier:
    """Elliptic Fourier descriptors of a polyline.

    Args:
        vertices: (M, 3) polyline vertices (e.g. chain-code voxels), any unit.
        harmonics: number of harmonics H >= 1.
        closed: True to close the polyline from its last vertex to its first; False to retrace it.

    Returns:
        The descriptors.

    Raises:
        TrajectoryError: fewer than 2 vertices or zero length.
    """
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[0] < 2:
        raise TrajectoryError(f"vertices must be (M >= 2, D), got shape {v.shape}")
    if harmonics < 1:
        raise TrajectoryError(f"harmonics must be >= 1, got {harmonics}")
    contour = _contour(v, closed)
    dp = np.diff(contour, axis=0)
    dt = np.sqrt(np.sum(dp**2, axis=1))
    keep = dt > 0
    dp, dt = dp[keep], dt[keep]
    if dt.size == 0:
        raise TrajectoryError(f"polyline of {v.shape[0]} vertices has zero length")
    t = np.concatenate([[0.0], np.cumsum(dt)])
    period = float(t[-1])
    n = np.arange(1, harmonics + 1)[:, None]
    phase = 2 * np.pi * n * t[None, :] / period  # (H, S + 1)
    slope = dp / dt[:, None]  # (S, 3)
    scale = period / (2 * np.pi**2 * n**2)  # (H, 1)
    a = scale * (np.diff(np.cos(phase), axis=1) @ slope)
    b = scale * (np.diff(np.sin(phase), axis=1) @ slope)
    starts = contour[:-1][keep]
    a0 = np.sum(dt[:, None] * (starts + 0.5 * dp), axis=0) / period
    return EllipticFourier(a0=a0, a=a, b=b, period=period, closed=closed)


def reconstruct(efd: EllipticFourier, t: npt.ArrayLike, harmonics: int | None = None) -> np.ndarray:
    """(M, 3) points of the series truncated to `harmonics` terms, at contour lengths `t` (M,)."""
    count = efd.a.shape[0] if harmonics is None else harmonics
    tt = np.asarray(t, dtype=np.float64)
    phase = 2 * np.pi * np.arange(1, count + 1)[None, :] * tt[:, None] / efd.period
    return efd.a0 + np.cos(phase) @ efd.a[:count] + np.sin(phase) @ efd.b[:count]


def reconstruction_error(
    vertices: npt.ArrayLike, efd: EllipticFourier, harmonics: int | None = None
) -> float:
    """RMS distance between the vertices and the truncated series at their contour lengths."""
    v = np.asarray(vertices, dtype=np.float64)
    t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(v, axis=0), axis=1))])
    err = reconstruct(efd, t, harmonics) - v
    return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))


def normalize(efd: EllipticFourier) -> EllipticFourier:
    """Descriptors normalized for translation, scale and (closed curves) starting point."""
    a, b = efd.a, efd.b
    if efd.closed:
        a1, b1 = a[0], b[0]
        theta = 0.5 * np.arctan2(2 * a1 @ b1, a1 @ a1 - b1 @ b1)
        major = a1 * np.cos(theta) + b1 * np.sin(theta)
        if major[np.argmax(np.abs(major))] < 0:
            theta += np.pi
        n = np.arange(1, a.shape[0] + 1)[:, None]
        c, s = np.cos(n * theta), np.sin(n * theta)
        a, b = a * c + b * s, -a * s + b * c
        size = float(np.linalg.norm(a[0]))
    else:
        size = float(np.linalg.norm(a[0]))
    if size <= 0:
        raise TrajectoryError("first harmonic is zero; the curve has no size to normalize by")
    return replace(efd, a0=np.zeros(3), a=a / size, b=b / size, period=efd.period / size)


def harmonic_magnitudes(efd: EllipticFourier) -> np.ndarray:
    """(H,) sqrt(|a_n|^2 + |b_n|^2): rotation- and starting-point-invariant harmonic sizes."""
    return np.sqrt(np.sum(efd.a**2, axis=1) + np.sum(efd.b**2, axis=1))

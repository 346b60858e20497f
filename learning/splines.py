"""Natural cubic splines through a curve's control points, with curvature, torsion and the Frenet
trihedron (tangent, normal, binormal) at any arc length.

Decisions (docs/learning-features.md):
- The spline is parametrized by the chord length of its control points (arc length when they are
  resampled equidistantly), with natural end conditions (zero second derivative at both ends, so
  the curvature goes to 0 at the ends; compare closed forms in the interior).
- A cubic's third derivative is piecewise constant and only O(h) accurate; torsion uses the
  piecewise-linear interpolant of the knot averages of r''' instead (O(h^2) on uniform knots).
- Where the curvature is below `straight_tol / length` the curve is flagged straight: there the
  torsion is defined as 0 and the normal is carried over from the neighbouring curved part
  (projected perpendicular to the tangent). Where the Frenet normal flips (inflections), its sign
  is kept continuous and the signed curvature changes sign instead; torsion is unaffected (flipping
  N flips B too, and dB/ds = -tau N holds with the same tau).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from learning.exceptions import TrajectoryError
from learning.preprocess import arc_length, as_samples

STRAIGHT_TOL = 1e-6  # curvature x curve length below which a sample counts as straight


@dataclass(frozen=True)
class Frames:
    """Differential geometry of a 3D curve at M arc-length samples.

    Attributes:
        s: (M,) arc length, unit of the points (m for positions).
        points: (M, 3) curve points.
        tangent, normal, binormal: (M, 3) unit Frenet trihedron; normal sign kept continuous.
        curvature: (M,) |kappa| >= 0, 1/unit.
        signed_curvature: (M,) kappa along the kept normal (negative after an inflection).
        torsion: (M,) tau, 1/unit; 0 where `straight`.
        speed: (M,) |dr/du| of the spline parameter (about 1 for arc-length knots).
        straight: (M,) True where the curvature is below the straightness tolerance.
    """

    s: np.ndarray
    points: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    binormal: np.ndarray
    curvature: np.ndarray
    signed_curvature: np.ndarray
    torsion: np.ndarray
    speed: np.ndarray
    straight: np.ndarray


def fit_spline(points: npt.ArrayLike) -> CubicSpline:
    """Natural cubic spline through (N, 3) control points, parametrized by chord length.

    Repeated consecutive points are dropped (they would give zero-length knot intervals).

    Raises:
        TrajectoryError: fewer than 3 distinct points.
    """
    arr = as_samples(points, min_samples=3, name="control points")
    s = arc_length(arr)
    keep = np.concatenate([[True], np.diff(s) > 0])
    if np.count_nonzero(keep) < 3:
        raise TrajectoryError(f"need >= 3 distinct control points, got {np.count_nonzero(keep)}")
    return CubicSpline(s[keep], arr[keep], bc_type="natural", axis=0)


def _third_derivative(spline: CubicSpline, u: np.ndarray) -> np.ndarray:
    """(M, D) r''' as the linear interpolant of its knot averages (see the module docstring)."""
    jerk = 6.0 * spline.c[0]  # (K-1, D) constant per interval
    knots = spline.x
    at_knots = np.concatenate([jerk[:1], 0.5 * (jerk[1:] + jerk[:-1]), jerk[-1:]])
    return np.column_stack([np.interp(u, knots, col) for col in at_knots.T])


def frames(
    spline: CubicSpline, u: npt.ArrayLike | None = None, *, straight_tol: float = STRAIGHT_TOL
) -> Frames:
    """Curvature, torsion and the Frenet trihedron of a 3D spline at parameters `u`.

    Args:
        spline: from fit_spline (3 output dimensions).
        u: (M,) spline parameters (arc length of the control polygon); default the knots.
        straight_tol: dimensionless; samples with curvature * total length below it are straight.

    Returns:
        The Frames at `u`.
    """
    u_arr = np.asarray(spline.x if u is None else u, dtype=np.float64)
    u_arr = np.clip(u_arr, spline.x[0], spline.x[-1])
    d1 = spline(u_arr, 1)
    d2 = spline(u_arr, 2)
    d3 = _third_derivative(spline, u_arr)
    if d1.ndim != 2 or d1.shape[1] != 3:
        raise TrajectoryError(f"frames need a 3D curve, got {d1.shape[-1]} dimensions")
    speed = np.linalg.norm(d1, axis=1)
    if np.any(speed <= 0):
        raise TrajectoryError("spline has a zero first derivative; drop repeated points")
    cross = np.cross(d1, d2)
    cross_norm = np.linalg.norm(cross, axis=1)
    curvature = cross_norm / speed**3
    length = float(spline.x[-1] - spline.x[0])
    straight = curvature * length < straight_tol
    safe = np.where(straight, 1.0, cross_norm**2)
    torsion = np.where(straight, 0.0, np.sum(cross * d3, axis=1) / safe)
    tangent = d1 / speed[:, None]
    binormal_raw = cross / np.where(straight, 1.0, cross_norm)[:, None]
    normal = np.cross(binormal_raw, tangent)
    normal, sign = _continuous_normals(tangent, normal, straight)
    binormal = np.cross(tangent, normal)
    return Frames(
        s=u_arr - spline.x[0],
        points=spline(u_arr),
        tangent=tangent,
        normal=normal,
        binormal=binormal,
        curvature=curvature,
        signed_curvature=curvature * sign,
        torsion=torsion,
        speed=speed,
        straight=straight,
    )


def _perpendicular(t: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to unit `t` (3,), from the axis least aligned with it."""
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(t)))] = 1.0
    v = axis - (axis @ t) * t
    return v / np.linalg.norm(v)


def _continuous_normals(
    tangent: np.ndarray, normal: np.ndarray, straight: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Normals with a continuous sign, carried across straight samples; (normals, sign +-1).

    Between consecutive curved samples the Frenet normal is flipped whenever it turns by more than
    90 degrees from the previous kept one (an inflection); straight samples take the nearest
    earlier curved sample's kept normal (the first curved one for a straight lead-in), projected
    perpendicular to their own tangent.
    """
    n = tangent.shape[0]
    sign = np.ones(n)
    curved = np.flatnonzero(~straight)
    if curved.size == 0:  # a straight line: one perpendicular, carried along
        ref = np.broadcast_to(_perpendicular(tangent[0]), (n, 3))
    else:
        dots = np.sum(normal[curved[1:]] * normal[curved[:-1]], axis=1)
        parity = np.concatenate([[0], np.cumsum(dots < 0)])
        sign[curved] = np.where(parity % 2 == 1, -1.0, 1.0)
        kept = normal * sign[:, None]
        last = np.maximum.accumulate(np.where(~straight, np.arange(n), -1))
        ref = kept[np.where(last < 0, curved[0], last)]
    proj = ref - np.sum(ref * tangent, axis=1)[:, None] * tangent
    norms = np.linalg.norm(proj, axis=1)
    carried = proj / np.maximum(norms, 1e-300)[:, None]
    out = np.where(straight[:, None], carried, normal * sign[:, None])
    for i in np.flatnonzero(straight & (norms < 1e-12)):  # tangent turned onto the carried normal
        out[i] = _perpendicular(tangent[i])
    return out, sign

"""One curve's low-level symbolic representations: spline with Frenet frames, chain codes on
the curve's lattice and elliptic Fourier descriptors of the chain code.

Works on any (N, 3) curve: positions (m), orientation rotation vectors (rad), forces (N).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from learning import chaincode as cc
from learning.exceptions import TrajectoryError
from learning.fourier import HARMONICS, EllipticFourier, elliptic_fourier, normalize
from learning.preprocess import arc_length, as_samples, resample_arc_length
from learning.splines import Frames, fit_spline, frames

CONTROL_EVERY = 10  # input samples per spline control point (equidistant in arc length)
MIN_CONTROL = 8  # fewest control points


@dataclass(frozen=True)
class CurveRepresentation:
    """The representations of one (N, 3) curve.

    Attributes:
        spline: natural cubic spline through the arc-length resampled control points.
        control_points: (C, 3) its control points.
        sample_frames: Frames at the N input samples (mapped to the spline by arc length).
        length: arc length of the input polyline, unit of the points.
        lattice: the chain-code lattice around the curve.
        path: (K, 3) 26-connected voxel path; `freeman` its (K - 1,) codes 0..25.
        orthogonal: (L, 3) 6-connected face-crossing voxel path; `bribiesca` its code.
        fourier: normalized elliptic Fourier descriptors of `path` (open curve, retraced).
    """

    spline: CubicSpline
    control_points: np.ndarray
    sample_frames: Frames
    length: float
    lattice: cc.Lattice
    path: np.ndarray
    freeman: np.ndarray
    orthogonal: np.ndarray
    bribiesca: cc.BribiescaCode
    fourier: EllipticFourier | None


def represent_curve(
    points: npt.ArrayLike,
    *,
    control_every: int = CONTROL_EVERY,
    cells: int = cc.LATTICE_CELLS,
    harmonics: int = HARMONICS,
) -> CurveRepresentation:
    """Spline, frames, chain codes and Fourier descriptors of a (N, 3) curve.

    Args:
        points: (N, 3) samples of the (smoothed) curve, any unit.
        control_every: input samples per control point.
        cells: lattice voxels along the bounding box's longest side.
        harmonics: Fourier harmonics.

    Raises:
        TrajectoryError: fewer than 4 samples, or a curve of zero length.
    """
    arr = as_samples(points, min_samples=4, name="curve")
    if arr.shape[1] != 3:
        raise TrajectoryError(f"curve must be (N, 3), got shape {arr.shape}")
    s = arc_length(arr)
    length = float(s[-1])
    if length <= 0:
        raise TrajectoryError(f"curve of {arr.shape[0]} samples has zero length")
    count = max(MIN_CONTROL, arr.shape[0] // max(1, control_every))
    _, control = resample_arc_length(arr, count)
    spline = fit_spline(control)
    u = spline.x[0] + s * ((spline.x[-1] - spline.x[0]) / length)
    sample_frames = frames(spline, u)
    lattice = cc.fit_lattice(control, cells=cells)
    span = float(spline.x[-1] - spline.x[0])

    def sampled(step_cells: float) -> np.ndarray:
        n = int(np.ceil(span / (lattice.cell * step_cells))) + 1
        return spline(np.linspace(spline.x[0], spline.x[-1], n))

    path = cc.lattice_path(lattice, sampled(cc.STEP_CELLS))
    orthogonal = cc.orthogonal_path(lattice, sampled(cc.DENSE_STEP_CELLS))
    fourier = None
    if len(path) >= 3:
        try:
            fourier = normalize(elliptic_fourier(path, harmonics, closed=False))
        except TrajectoryError:  # all harmonics zero: no shape to normalize
            fourier = None
    return CurveRepresentation(
        spline=spline,
        control_points=control,
        sample_frames=sample_frames,
        length=length,
        lattice=lattice,
        path=path,
        freeman=cc.freeman_encode(path),
        orthogonal=orthogonal,
        bribiesca=cc.bribiesca_encode(orthogonal),
        fourier=fourier,
    )

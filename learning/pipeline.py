"""The low-level stage for one arm: smooth, then represent POS, ORI and FORCE curves and compute
window features. Takes plain arrays and the sample times, so any recording or CSV import works.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from learning.exceptions import TrajectoryError
from learning.features import FEATURE_STEP, FEATURE_WINDOW, FeatureMatrix, window_features
from learning.orientation import rotation_vectors
from learning.preprocess import FORCE_WINDOW, POSITION_WINDOW, as_samples, moving_average
from learning.representation import CurveRepresentation, represent_curve


@dataclass(frozen=True)
class ArmLowLevel:
    """Smoothed curves, their representations and the window features of one arm.

    Attributes:
        t: (N,) sample times, seconds.
        positions, orientations, forces: (N, 3) smoothed POS (m), ORI (rotation vector relative
            to the first sample, rad) and FORCE (N) curves.
        position, orientation, force: their representations; None for a curve of zero length
            (e.g. forces that stay 0 when nothing is touched).
        features: window features of the position and force curves.
    """

    t: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray
    forces: np.ndarray
    position: CurveRepresentation
    orientation: CurveRepresentation | None
    force: CurveRepresentation | None
    features: FeatureMatrix


def _maybe(points: np.ndarray) -> CurveRepresentation | None:
    try:
        return represent_curve(points)
    except TrajectoryError:
        return None


def arm_low_level(
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    quaternions: npt.ArrayLike,
    forces: npt.ArrayLike,
    *,
    position_window: int = POSITION_WINDOW,
    force_window: int = FORCE_WINDOW,
    feature_window: int = FEATURE_WINDOW,
    feature_step: int = FEATURE_STEP,
) -> ArmLowLevel:
    """Runs the low-level stage on one arm's uniformly sampled curves.

    Args:
        t: (N,) sample times, seconds (uniform; resample_uniform others first).
        positions: (N, 3) tip positions, metres.
        quaternions: (N, 4) tip orientations, wxyz.
        forces: (N, 3) tip forces, newtons.
        position_window, force_window: moving-average windows, samples (positions and
            orientations use position_window).
        feature_window, feature_step: feature windows, samples.

    Raises:
        TrajectoryError: bad shapes, or positions that never move.
    """
    times = np.asarray(t, dtype=np.float64)
    pos = moving_average(as_samples(positions, min_samples=4, name="positions"), position_window)
    ori = moving_average(rotation_vectors(quaternions), position_window)
    frc = moving_average(as_samples(forces, name="forces"), force_window)
    if not (times.shape == (pos.shape[0],) and ori.shape == pos.shape == frc.shape):
        raise TrajectoryError(
            f"t {times.shape}, positions {pos.shape}, quaternions -> {ori.shape} and forces "
            f"{frc.shape} must have the same number of samples"
        )
    position = represent_curve(pos)
    fr = position.sample_frames
    features = window_features(
        times,
        pos,
        frc,
        curvature=fr.curvature,
        torsion=fr.torsion,
        lattice=position.lattice,
        window=feature_window,
        step=feature_step,
    )
    return ArmLowLevel(
        t=times,
        positions=pos,
        orientations=ori,
        forces=frc,
        position=position,
        orientation=_maybe(ori),
        force=_maybe(frc),
        features=features,
    )

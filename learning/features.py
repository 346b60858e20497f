"""Feature vectors per sliding window, for the HMMs of the later stages.

Per sample: the position curve's curvature and |torsion| (from its spline frames), speed, force
magnitude and its time derivative, and the lattice voxel of the position. Per window of `window`
samples every `step` samples: the means of the per-sample values and three shape properties of the
window's stretch of voxel path:
- straightness: lattice distance from first to last voxel / lattice path length (1 for a
  straight move along a lattice axis; an oblique digital line is a staircase, e.g. 0.81 for the
  direction (5, 2, 1));
- compactness: radius of gyration of the voxels / path length (about 0.29 for a straight stretch,
  smaller for a coiled one; 0 when it did not move);
- eccentricity: sqrt(1 - l2 / l1) of the voxels' covariance eigenvalues l1 >= l2 >= l3 (0 round in
  its main plane, 1 a line).
Window means use cumulative sums, so the cost is O(N) whatever the window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from learning.chaincode import Lattice
from learning.exceptions import TrajectoryError
from learning.preprocess import as_samples

FEATURE_WINDOW = 128  # samples per feature window
FEATURE_STEP = 64  # samples between window starts
FEATURE_NAMES = (
    "curvature_per_m",
    "abs_torsion_per_m",
    "speed_m_per_s",
    "force_n",
    "force_rate_n_per_s",
    "chain_straightness",
    "chain_compactness",
    "chain_eccentricity",
)


@dataclass(frozen=True)
class FeatureMatrix:
    """Feature vectors of W windows.

    Attributes:
        t: (W,) window centre times, seconds.
        start: (W,) first sample index of each window.
        values: (W, F) features in the order of `names`.
        names: the F feature names, with units.
    """

    t: np.ndarray
    start: np.ndarray
    values: np.ndarray
    names: tuple[str, ...]


def _window_sums(x: np.ndarray, starts: np.ndarray, window: int) -> np.ndarray:
    """(W, ...) sums of x[start : start + window] along axis 0."""
    csum = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    return csum[starts + window] - csum[starts]


def window_features(
    t: npt.ArrayLike,
    positions: npt.ArrayLike,
    forces: npt.ArrayLike,
    *,
    curvature: npt.ArrayLike,
    torsion: npt.ArrayLike,
    lattice: Lattice,
    window: int = FEATURE_WINDOW,
    step: int = FEATURE_STEP,
) -> FeatureMatrix:
    """Feature vectors of sliding windows (see the module docstring).

    Args:
        t: (N,) sample times, seconds, increasing.
        positions: (N, 3) smoothed positions, metres.
        forces: (N, 3) smoothed forces, newtons.
        curvature, torsion: (N,) of the position curve at the samples, 1/m.
        lattice: the position curve's chain-code lattice.
        window: samples per window (clipped to N).
        step: samples between window starts, >= 1.

    Returns:
        The FeatureMatrix (W = (N - window) // step + 1 windows).
    """
    times = np.asarray(t, dtype=np.float64)
    pos = as_samples(positions, name="positions")
    frc = as_samples(forces, name="forces")
    n = pos.shape[0]
    kappa = np.asarray(curvature, dtype=np.float64)
    tau = np.asarray(torsion, dtype=np.float64)
    if not (times.shape == kappa.shape == tau.shape == (n,)) or frc.shape != (n, 3):
        raise TrajectoryError(
            f"t {times.shape}, curvature {kappa.shape}, torsion {tau.shape} must be ({n},) and "
            f"forces {frc.shape} ({n}, 3)"
        )
    if step < 1:
        raise TrajectoryError(f"step must be >= 1 sample, got {step}")
    window = min(max(window, 2), n)
    starts = np.arange(0, n - window + 1, step)
    speed = np.linalg.norm(np.gradient(pos, times, axis=0), axis=1)
    fmag = np.linalg.norm(frc, axis=1)
    frate = np.gradient(fmag, times)
    per_sample = np.column_stack([kappa, np.abs(tau), speed, fmag, frate])
    means = _window_sums(per_sample, starts, window) / window

    vox = lattice.voxels(pos).astype(np.float64)
    step_len = np.concatenate([[0.0], np.linalg.norm(np.diff(vox, axis=0), axis=1)])
    last = starts + window - 1
    path_len = _window_sums(step_len, starts + 1, window - 1)
    chord = np.linalg.norm(vox[last] - vox[starts], axis=1)
    moved = path_len > 0
    safe_len = np.where(moved, path_len, 1.0)
    straightness = np.where(moved, chord / safe_len, 1.0)
    mean = _window_sums(vox, starts, window) / window
    outer = _window_sums(vox[:, :, None] * vox[:, None, :], starts, window) / window
    cov = outer - mean[:, :, None] * mean[:, None, :]
    eig = np.clip(np.linalg.eigvalsh(cov), 0.0, None)  # ascending
    gyration = np.sqrt(eig.sum(axis=1))
    compactness = np.where(moved, gyration / safe_len, 0.0)
    eccentricity = np.where(
        eig[:, 2] > 0, np.sqrt(1 - eig[:, 1] / np.maximum(eig[:, 2], 1e-300)), 0.0
    )
    values = np.column_stack([means, straightness, compactness, eccentricity])
    centre = times[starts] + 0.5 * (times[last] - times[starts])
    return FeatureMatrix(t=centre, start=starts, values=values, names=FEATURE_NAMES)

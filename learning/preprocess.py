"""Preprocessing of sampled trajectories: tremor filtering, resampling, translation.

Everything works on plain arrays of shape (N, D) (or (N,)) with the sample rate or the sample times
passed in, so it serves any trajectory, not only the workcell's 500 Hz recordings.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import signal

from learning.exceptions import TrajectoryError

POSITION_WINDOW = 256  # samples, sliding-window average of positions (the paper's value)
FORCE_WINDOW = 128  # samples, sliding-window average of forces (the paper's value)
TREMOR_HZ = 10.0  # Hz, centre of physiological hand tremor (8-12 Hz)
LOWPASS_CUTOFF_HZ = 4.0  # Hz, default cut-off of the zero-phase low-pass alternative
LOWPASS_ORDER = 4  # Butterworth order of one pass (filtfilt doubles it)


def as_samples(x: npt.ArrayLike, *, min_samples: int = 2, name: str = "trajectory") -> np.ndarray:
    """Returns `x` as a finite float64 (N, D) array, raising TrajectoryError otherwise.

    A (N,) input becomes (N, 1).
    """
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise TrajectoryError(f"{name} must be (N,) or (N, D), got shape {arr.shape}")
    if arr.shape[0] < min_samples:
        raise TrajectoryError(f"{name} needs >= {min_samples} samples, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise TrajectoryError(f"{name} has {int(np.sum(~np.isfinite(arr)))} non-finite values")
    return arr


def window_for_rate(rate_hz: float, period_s: float = 1.0 / TREMOR_HZ) -> int:
    """Samples in one period at `rate_hz`: the moving-average window that nulls that frequency."""
    if rate_hz <= 0 or period_s <= 0:
        raise TrajectoryError(f"rate_hz {rate_hz} and period_s {period_s} must be > 0")
    return max(1, round(rate_hz * period_s))


def moving_average(x: npt.ArrayLike, window: int = POSITION_WINDOW) -> np.ndarray:
    """Centred sliding-window average with point-reflected edges.

    The window is centred on each sample, so the output has no lag. An even window of W samples is
    applied as W + 1 taps with half weights at both ends (the centred "2 x W" average), which keeps
    it centred. The edges are padded by point reflection about the end samples
    (x[0] - (x[k] - x[0])), so the output has the input's length, keeps the end values of linear
    stretches and does not bend towards the interior.

    Args:
        x: (N,) or (N, D) samples at a uniform rate, any unit.
        window: window length, samples (>= 1); POSITION_WINDOW or FORCE_WINDOW for the paper's.

    Returns:
        The smoothed samples, same shape as `x`.
    """
    raw = np.asarray(x, dtype=np.float64)
    arr = as_samples(raw, min_samples=2, name="moving_average input")
    if window < 1:
        raise TrajectoryError(f"window must be >= 1 sample, got {window}")
    half = window // 2
    if half == 0:
        return raw.copy()
    ref = arr[0]
    padded = np.pad(arr - ref, ((half, half), (0, 0)), mode="reflect", reflect_type="odd")
    csum = np.concatenate([np.zeros((1, arr.shape[1])), np.cumsum(padded, axis=0)])
    n = arr.shape[0]
    if window % 2:  # taps i-half .. i+half
        out = (csum[window : window + n] - csum[:n]) / window
    else:  # mean of the two boxcars i-half .. i+half-1 and i-half+1 .. i+half
        lo = csum[window : window + n] - csum[:n]
        hi = csum[window + 1 : window + 1 + n] - csum[1 : 1 + n]
        out = (lo + hi) / (2 * window)
    return (out + ref).reshape(raw.shape)


def lowpass(
    x: npt.ArrayLike,
    rate_hz: float,
    *,
    cutoff_hz: float = LOWPASS_CUTOFF_HZ,
    order: int = LOWPASS_ORDER,
) -> np.ndarray:
    """Zero-phase Butterworth low-pass (forward and backward, scipy's sosfiltfilt).

    Args:
        x: (N,) or (N, D) samples at `rate_hz`.
        rate_hz: sample rate, Hz.
        cutoff_hz: -3 dB frequency of one pass, Hz (below rate_hz / 2).
        order: filter order of one pass.

    Returns:
        The filtered samples, same shape as `x`, with no phase lag.
    """
    raw = np.asarray(x, dtype=np.float64)
    arr = as_samples(raw, min_samples=2, name="lowpass input")
    if not 0 < cutoff_hz < rate_hz / 2:
        raise TrajectoryError(
            f"cutoff_hz {cutoff_hz} must be in (0, {rate_hz / 2}) at {rate_hz} Hz"
        )
    sos = signal.butter(order, cutoff_hz, btype="low", fs=rate_hz, output="sos")
    padlen = min(arr.shape[0] - 1, 3 * round(rate_hz / cutoff_hz))
    return signal.sosfiltfilt(sos, arr, axis=0, padlen=padlen).reshape(raw.shape)


def resample_uniform(
    t: npt.ArrayLike, x: npt.ArrayLike, rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of samples at arbitrary increasing times onto a uniform grid.

    Args:
        t: (N,) sample times, seconds, strictly increasing.
        x: (N,) or (N, D) samples.
        rate_hz: rate of the output grid, Hz.

    Returns:
        (t_new (M,) seconds from t[0], x_new (M, D) or (M,)), M = floor((t[-1]-t[0]) rate) + 1.
    """
    times = np.asarray(t, dtype=np.float64)
    raw = np.asarray(x, dtype=np.float64)
    arr = as_samples(raw, name="resample_uniform samples")
    if times.shape != (arr.shape[0],) or np.any(np.diff(times) <= 0):
        raise TrajectoryError(f"t must be strictly increasing with shape ({arr.shape[0]},)")
    if rate_hz <= 0:
        raise TrajectoryError(f"rate_hz must be > 0, got {rate_hz}")
    count = int(np.floor((times[-1] - times[0]) * rate_hz + 1e-9)) + 1
    grid = times[0] + np.arange(count) / rate_hz
    out = np.column_stack([np.interp(grid, times, col) for col in arr.T])
    return grid, out.reshape((count, *raw.shape[1:]))


def arc_length(points: npt.ArrayLike) -> np.ndarray:
    """(N,) cumulative polyline length of (N, D) points from the first, same unit as the points."""
    arr = as_samples(points, min_samples=1, name="points")
    steps = np.sqrt(np.sum(np.diff(arr, axis=0) ** 2, axis=1))
    return np.concatenate([[0.0], np.cumsum(steps)])


def resample_arc_length(points: npt.ArrayLike, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Points equidistant in arc length along the polyline through `points`.

    Stationary samples (zero-length steps) are skipped, so dwelling does not bunch the output.

    Args:
        points: (N, D) polyline vertices.
        count: number of output points, >= 2 (first and last are the polyline's ends).

    Returns:
        (s (count,) arc length of each output point, points (count, D)).

    Raises:
        TrajectoryError: if the polyline has zero length.
    """
    arr = as_samples(points, name="points")
    if count < 2:
        raise TrajectoryError(f"count must be >= 2, got {count}")
    s = arc_length(arr)
    if s[-1] <= 0:
        raise TrajectoryError(f"polyline of {arr.shape[0]} points has zero length")
    keep = np.concatenate([[True], np.diff(s) > 0])
    s, arr = s[keep], arr[keep]
    s_new = np.linspace(0.0, s[-1], count)
    out = np.column_stack([np.interp(s_new, s, col) for col in arr.T])
    return s_new, out


def to_positive_quadrant(
    points: npt.ArrayLike, *, margin: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Translates (N, D) points so that every coordinate is >= `margin` (the chain code's frame).

    Returns:
        (shifted points (N, D), offset (D,) that was added).
    """
    arr = as_samples(points, min_samples=1, name="points")
    offset = margin - arr.min(axis=0)
    return arr + offset, offset

"""Synthetic smooth 3D curves for the alignment and match tests."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

STEP = 2e-4  # m between the synthetic curves' points


def smooth_curve(rng: np.random.Generator, n: int, *, sigma: float = 10.0) -> np.ndarray:
    """(n, 3) points STEP apart whose tangent wanders smoothly (bends on a ~2 mm scale)."""
    noise = gaussian_filter1d(rng.normal(0.0, 1.0, (n, 3)), sigma, axis=0)
    noise /= noise.std()
    drift = rng.normal(0.0, 1.0, 3)
    tangent = drift / np.linalg.norm(drift) + 3.0 * noise
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    return np.cumsum(tangent * STEP, axis=0)


def chain(parts: list[np.ndarray]) -> np.ndarray:
    """Curves joined end to start (translated, not rotated)."""
    out = [parts[0]]
    for part in parts[1:]:
        out.append(part - part[0] + out[-1][-1])
    return np.concatenate(out)

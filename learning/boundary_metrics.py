"""Matching detected boundaries to true ones within a tolerance, and the F1 score.

A detected boundary matches a true one when they are at most `tolerance_s` apart; each boundary
matches at most once (one-to-one). The matching is the maximum one-to-one matching of the
interval graph, found greedily in time order: for sorted times, taking the earliest unmatched
true boundary within reach of each detection in turn is optimal (the classic two-pointer
argument for interval matching on a line), so no Hungarian solver is needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from learning.exceptions import LearningError

BOUNDARY_TOLERANCE_S = 0.15  # s, the tolerance for a boundary to count as found


@dataclass(frozen=True)
class BoundaryScore:
    """Counts and rates of one comparison (or of several, summed)."""

    true_positives: int
    detected: int
    actual: int

    @property
    def precision(self) -> float:
        return self.true_positives / self.detected if self.detected else 1.0

    @property
    def recall(self) -> float:
        return self.true_positives / self.actual if self.actual else 1.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r > 0 else 0.0

    def __add__(self, other: BoundaryScore) -> BoundaryScore:
        return BoundaryScore(
            self.true_positives + other.true_positives,
            self.detected + other.detected,
            self.actual + other.actual,
        )


def match_boundaries(
    detected: npt.ArrayLike, actual: npt.ArrayLike, *, tolerance_s: float = BOUNDARY_TOLERANCE_S
) -> list[tuple[int, int]]:
    """One-to-one matches (index in sorted detected, index in sorted actual) within tolerance.

    Args:
        detected: (K,) detected boundary times, s.
        actual: (M,) true boundary times, s.
        tolerance_s: largest |detected - actual| that counts as a match, s.

    Returns:
        Pairs of indices into the sorted arrays, a maximum matching.

    Raises:
        LearningError: for a negative tolerance.
    """
    if tolerance_s < 0:
        raise LearningError(f"tolerance_s should be >= 0, got {tolerance_s}")
    d = np.sort(np.asarray(detected, dtype=float).ravel())
    a = np.sort(np.asarray(actual, dtype=float).ravel())
    pairs: list[tuple[int, int]] = []
    i = j = 0
    while i < len(d) and j < len(a):
        if a[j] < d[i] - tolerance_s:
            j += 1  # this true boundary is out of reach of every later detection
        elif d[i] < a[j] - tolerance_s:
            i += 1  # this detection reaches no true boundary
        else:
            pairs.append((i, j))
            i += 1
            j += 1
    return pairs


def score_boundaries(
    detected: npt.ArrayLike, actual: npt.ArrayLike, *, tolerance_s: float = BOUNDARY_TOLERANCE_S
) -> BoundaryScore:
    """Precision, recall and F1 of `detected` against `actual` (both in s)."""
    pairs = match_boundaries(detected, actual, tolerance_s=tolerance_s)
    return BoundaryScore(len(pairs), int(np.size(detected)), int(np.size(actual)))

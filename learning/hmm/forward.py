"""The forward recursion in log space, written from the fitted parameters.

log alpha_t(j) = log sum_i exp(log alpha_{t-1}(i) + log A_ij) + log b_j(o_t). The sum is taken
as m + log(exp(log alpha - m) @ A) with m the largest log alpha, which is the log-sum-exp
(exact, and stable because every term is at most 1 before the product). hmmlearn's `score`
reruns this over the whole prefix for every new observation; `ForwardFilter.step` costs one
matrix-vector product per observation.
"""

from __future__ import annotations

import numpy as np

from learning.hmm.exceptions import HMMError


def _step(log_alpha: np.ndarray, trans: np.ndarray, log_b: np.ndarray) -> np.ndarray:
    m = float(np.max(log_alpha))
    if not np.isfinite(m):
        raise HMMError("forward recursion: every state has zero probability")
    with np.errstate(divide="ignore"):
        return m + np.log(np.exp(log_alpha - m) @ trans) + log_b


def logsumexp(x: np.ndarray) -> float:
    """log sum exp of a vector (-inf for an empty or all -inf one)."""
    if x.size == 0:
        return float("-inf")
    m = float(np.max(x))
    if not np.isfinite(m):
        return m
    return m + float(np.log(np.sum(np.exp(x - m))))


def forward_log_likelihood(
    log_start: np.ndarray, log_trans: np.ndarray, log_b: np.ndarray
) -> float:
    """log P(o_1..o_T) of a whole sequence.

    Args:
        log_start: (S,) log start probabilities.
        log_trans: (S, S) log transition probabilities.
        log_b: (T, S) log emission densities.
    """
    f = ForwardFilter(log_start, np.exp(log_trans))
    for row in log_b:
        f.step(row)
    return f.log_likelihood()


class ForwardFilter:
    """Streaming forward filter: `step` takes one observation's log emissions (S,)."""

    def __init__(self, log_start: np.ndarray, trans: np.ndarray) -> None:
        """Args: log_start (S,) log start probabilities; trans (S, S) transition matrix."""
        self.log_start = np.asarray(log_start, dtype=np.float64)
        self.trans = np.asarray(trans, dtype=np.float64)
        if self.trans.shape != (self.log_start.size,) * 2:
            raise HMMError(
                f"transition matrix {self.trans.shape} does not match {self.log_start.size} states"
            )
        self.log_alpha: np.ndarray | None = None
        self.t = 0

    def step(self, log_b: np.ndarray) -> None:
        """Advance by one observation with log emission densities log_b (S,)."""
        if self.log_alpha is None:
            self.log_alpha = self.log_start + log_b
        else:
            self.log_alpha = _step(self.log_alpha, self.trans, log_b)
        self.t += 1

    def log_likelihood(self, log_end: np.ndarray | None = None) -> float:
        """log P(o_1..o_t), optionally times the end probabilities log_end (S,)."""
        if self.log_alpha is None:
            return 0.0
        return logsumexp(self.log_alpha if log_end is None else self.log_alpha + log_end)

    def posterior(self) -> np.ndarray:
        """(S,) P(state_t | o_1..o_t)."""
        if self.log_alpha is None:
            return np.exp(self.log_start - logsumexp(self.log_start))
        return np.exp(self.log_alpha - logsumexp(self.log_alpha))

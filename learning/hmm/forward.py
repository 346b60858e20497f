"""The forward recursion in log space, written from the fitted parameters.

log alpha_t(j) = log sum_i exp(log alpha_{t-1}(i) + log A_ij) + log b_j(o_t), each column's
log-sum-exp taken about its own largest term, over the nonzero transitions only (a composite's
transition matrix is sparse: chains, and exits to first states). A shared maximum with a dense
matrix product would be faster but is not exact: a state reachable only from states more than
745 nats below the best one would get probability 0, and lose the likelihood when the
observations later favour it. hmmlearn's `score` reruns the recursion over the whole prefix
for every new observation; `ForwardFilter.step` costs one pass over the nonzero transitions.
"""

from __future__ import annotations

import numpy as np

from learning.hmm.exceptions import HMMError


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
        cols, rows = np.nonzero(self.trans.T)  # sorted by column
        # A state nothing leads to (the opening rest) gets one -inf entry, so every column
        # has a segment.
        lonely = np.setdiff1d(np.arange(self.log_start.size), cols)
        with np.errstate(divide="ignore"):
            log_a = np.log(self.trans[rows, cols])
        order = np.argsort(np.concatenate([cols, lonely]), kind="stable")
        cols = np.concatenate([cols, lonely])[order]
        rows = np.concatenate([rows, lonely])[order]
        self._rows = rows
        self._log_a = np.concatenate([log_a, np.full(lonely.size, -np.inf)])[order]
        self._starts = np.flatnonzero(np.concatenate([[True], cols[1:] != cols[:-1]]))
        self._col = cols
        self.log_alpha: np.ndarray | None = None
        self.t = 0

    def step(self, log_b: np.ndarray) -> None:
        """Advance by one observation with log emission densities log_b (S,)."""
        if self.log_alpha is None:
            self.log_alpha = self.log_start + log_b
        else:
            vals = self.log_alpha[self._rows] + self._log_a
            top = np.maximum.reduceat(vals, self._starts)
            top = np.where(np.isfinite(top), top, 0.0)
            sums = np.add.reduceat(np.exp(vals - top[self._col]), self._starts)
            with np.errstate(divide="ignore"):
                self.log_alpha = top + np.log(sums) + log_b
            if not np.isfinite(np.max(self.log_alpha)):
                raise HMMError(f"forward recursion: every state has zero probability at {self.t}")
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

"""The forward recursion in log space, written from the fitted parameters.

log alpha_t(j) = log sum_i exp(log alpha_{t-1}(i) + log A_ij) + log b_j(o_t), each column's
log-sum-exp taken about its own largest term, over the nonzero transitions only (a composite's
transition matrix is sparse: chains, and exits to first states). A shared maximum with a dense
matrix product would be faster but is not exact: a state reachable only from states more than
745 nats below the best one would get probability 0, and lose the likelihood when the
observations later favour it. hmmlearn's `score` reruns the recursion over the whole prefix
for every new observation; `ForwardFilter.step` costs one pass over the nonzero transitions,
in a compiled kernel (`learning/hmm/stream_kernels.column_logsumexp`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from learning.hmm.exceptions import HMMError
from learning.hmm.stream_kernels import add_and_max, column_logsumexp

DENSE_FAN_IN = 8  # predecessors from which a column joins the dense block
BLOCK_MIN = 1e-250  # smallest block entry for which the shared maximum stays exact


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

    def __init__(self, log_start: np.ndarray, trans: np.ndarray | sp.spmatrix) -> None:
        """Args: log_start (S,) log start probabilities; trans (S, S) transition matrix, dense
        or scipy sparse (a sparse one runs on its nonzeros alone, without the dense block)."""
        self.log_start = np.asarray(log_start, dtype=np.float64)
        n = self.log_start.size
        if trans.shape != (n, n):
            raise HMMError(f"transition matrix {trans.shape} does not match {n} states")
        self._dense = self._feed = np.zeros(0, dtype=np.int64)
        self._block = np.zeros((0, 0))
        if sp.issparse(trans):
            coo = sp.coo_matrix(trans)
            nz = coo.data > 0
            order = np.lexsort((coo.row[nz], coo.col[nz]))
            cols, rows = coo.col[nz][order], coo.row[nz][order]
            probs = coo.data[nz][order].astype(np.float64)
        else:
            dense_trans = np.asarray(trans, dtype=np.float64)
            cols, rows = np.nonzero(dense_trans.T)  # sorted by column
            # Columns with many predecessors (a composite's first states: every primitive's
            # last state and every rest leads there) and the rows that lead to all of them form
            # a block B = trans[R][:, D] without zeros. One shared maximum over R is exact for
            # it: each column keeps its largest term exp(0) B_ij > 0, and what underflows is
            # below 1e-308 of that. It runs dense, through BLAS; the other entries stay sparse,
            # and the two parts of a column in D are added in log space.
            fan_in = np.bincount(cols, minlength=n)
            dense = np.flatnonzero(fan_in >= DENSE_FAN_IN)
            feed = np.flatnonzero(
                np.all(dense_trans[:, dense] > BLOCK_MIN, axis=1)
                if dense.size
                else np.zeros(n, bool)
            )
            if dense.size and feed.size:
                self._dense, self._feed = dense, feed
                self._block = dense_trans[np.ix_(feed, dense)]
                keep = ~(np.isin(cols, dense) & np.isin(rows, feed))
                cols, rows = cols[keep], rows[keep]
            probs = dense_trans[rows, cols]
        # A column without a sparse entry (the opening rest; a column of the block alone)
        # gets one -inf entry, so every column has a segment.
        lonely = np.setdiff1d(np.arange(n), cols)
        with np.errstate(divide="ignore"):
            log_a = np.log(probs)
        order = np.argsort(np.concatenate([cols, lonely]), kind="stable")
        cols = np.concatenate([cols, lonely])[order]
        rows = np.concatenate([rows, lonely])[order]
        self._rows = rows
        self._log_a = np.concatenate([log_a, np.full(lonely.size, -np.inf)])[order]
        self._starts = np.flatnonzero(np.concatenate([[True], cols[1:] != cols[:-1]]))
        self.log_alpha: np.ndarray | None = None
        self.t = 0

    def step(self, log_b: np.ndarray) -> None:
        """Advance by one observation with log emission densities log_b (S,)."""
        if self.log_alpha is None:
            self.log_alpha = self.log_start + log_b
        else:
            la = self.log_alpha
            self.log_alpha = out = np.empty(la.size)
            column_logsumexp(la, self._rows, self._log_a, self._starts, out)
            if self._dense.size:
                a = la[self._feed]
                m = float(np.max(a))
                if np.isfinite(m):
                    d = self._dense
                    with np.errstate(divide="ignore"):
                        out[d] = np.logaddexp(out[d], m + np.log(np.exp(a - m) @ self._block))
            if not np.isfinite(add_and_max(out, log_b)):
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

"""The streaming recognizer's compiled kernels against their numpy definitions."""

import numpy as np
from scipy.special import logsumexp

from learning.hmm.stream_kernels import add_and_max, column_logsumexp, still_window
from learning.library import MAX_HOLD_TURN_RAD, MIN_EXTENT_M
from learning.primitives import geodesic_angles


def _still_reference(pos: np.ndarray, quat: np.ndarray, oldest: int) -> bool:
    """The definition: bounding-box diagonal and turn from the oldest sample, in numpy."""
    q = np.roll(quat, -oldest, axis=0)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    box = float(np.linalg.norm(np.ptp(pos, axis=0)))
    turn = float(geodesic_angles(q, np.broadcast_to(q[0], q.shape)).max())
    return box < MIN_EXTENT_M and turn < MAX_HOLD_TURN_RAD


def test_still_window_agrees_with_the_box_and_turn_definition_near_both_thresholds():
    rng = np.random.default_rng(7)
    verdicts = []
    for _ in range(400):
        k = 100
        # a box of 0.6-1.4 times the threshold's side, and turns of 0.6-1.4 times its angle
        side = MIN_EXTENT_M / np.sqrt(3) * rng.uniform(0.6, 1.4)
        pos = rng.uniform(0.0, side, (k, 3)) + rng.uniform(-0.05, 0.05, 3)
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        angle = MAX_HOLD_TURN_RAD * rng.uniform(0.0, 1.4) * rng.uniform(0, 1, k)
        quat = np.column_stack([np.cos(angle / 2), np.sin(angle / 2)[:, None] * axis])
        quat *= rng.uniform(0.5, 2.0, (k, 1))  # any norm
        quat[rng.uniform(size=k) < 0.5] *= -1.0  # either sign of the same rotation
        oldest = int(rng.integers(k))
        got = still_window(pos, quat, oldest, MIN_EXTENT_M, MAX_HOLD_TURN_RAD)
        assert got == _still_reference(pos, quat, oldest)
        verdicts.append(got)
    assert 50 < sum(verdicts) < 350  # both verdicts were tested


def test_column_logsumexp_is_each_segments_logsumexp_far_below_the_best_state_too():
    rng = np.random.default_rng(3)
    n_states, nnz = 40, 300
    la = rng.normal(0.0, 300.0, n_states)  # spreads far beyond exp's range
    la[rng.uniform(size=n_states) < 0.2] = -np.inf
    rows = rng.integers(0, n_states, nnz)
    log_a = np.log(rng.uniform(1e-6, 1.0, nnz))
    cuts = np.sort(rng.choice(np.arange(1, nnz), 24, replace=False))
    starts = np.concatenate([[0], cuts]).astype(np.int64)
    la[rows[starts[3] : starts[4]]] = -np.inf  # one segment without a finite term
    out = np.empty(starts.size)
    column_logsumexp(la, rows, log_a, starts, out)
    bounds = np.concatenate([starts, [nnz]])
    want = np.array(
        [logsumexp(la[rows[a:b]] + log_a[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
    )
    assert np.isneginf(want[3])
    np.testing.assert_array_equal(np.isneginf(out), np.isneginf(want))
    finite = np.isfinite(want)
    np.testing.assert_allclose(out[finite], want[finite], rtol=1e-12, atol=1e-9)
    # columns near the best state and columns more than 745 nats below it (exp underflows
    # there), which one maximum shared by all states would lose
    below = want[finite] < la.max() - 745.0
    assert below.any() and (~below).any()


def test_add_and_max_adds_in_place_and_returns_the_largest():
    out = np.array([-np.inf, 1.0, -3.0])
    top = add_and_max(out, np.array([5.0, -2.0, 1.5]))
    np.testing.assert_array_equal(out, [-np.inf, -1.0, -1.5])
    assert top == -1.0
    assert add_and_max(np.full(2, -np.inf), np.zeros(2)) == -np.inf

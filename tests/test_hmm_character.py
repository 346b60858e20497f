"""Character HMMs: left-to-right topology, size from the data, isolated recognition."""

from __future__ import annotations

import numpy as np

from learning.hmm.character import fit_character, recognize_isolated

F = 8


def _instance(rng: np.random.Generator, levels: list[float], length: int) -> np.ndarray:
    """A sequence stepping through `levels` (feature 0) in equal parts, with noise."""
    parts = np.array_split(np.arange(length), len(levels))
    x = 0.3 * rng.standard_normal((length, F))
    for lev, idx in zip(levels, parts, strict=True):
        x[idx, 0] += lev
        x[idx, 1] -= lev
    return x


def test_left_to_right_topology_and_state_count_from_data():
    rng = np.random.default_rng(0)
    seqs = [_instance(rng, [-3.0, 0.0, 3.0], int(rng.integers(40, 60))) for _ in range(6)]
    c = fit_character("p1", seqs)
    assert c.startprob[0] == 1.0 and np.all(c.startprob[1:] == 0.0)
    assert np.all(np.tril(c.transmat, -1) == 0.0)  # never back
    assert np.all(np.triu(c.transmat, 2) == 0.0)  # never skips a state
    np.testing.assert_allclose(c.transmat.sum(axis=1), 1.0, atol=1e-12)
    assert c.n_states == 3  # BIC finds the three levels
    np.testing.assert_allclose(c.means[:, 0], [-3.0, 0.0, 3.0], atol=0.2)
    assert 0.02 < c.exit_prob < 0.2  # about 1 / (50 / 3) observations in the last state


def test_own_score_equals_hmmlearn_score():
    rng = np.random.default_rng(1)
    seqs = [_instance(rng, [1.0, -1.0], 30) for _ in range(4)]
    c = fit_character("p1", seqs)
    x = _instance(rng, [1.0, -1.0], 35)
    ref = c.to_hmmlearn().score(x)
    assert abs(c.score(x) - ref) <= 1e-9 * abs(ref)


def test_isolated_instances_are_recognized():
    rng = np.random.default_rng(2)
    shapes = {"a": [-2.0, 2.0], "b": [2.0, -2.0], "c": [0.0, 3.0, 0.0]}
    models = [
        fit_character(k, [_instance(rng, v, 45) for _ in range(5)]) for k, v in shapes.items()
    ]
    hits = 0
    for k, v in shapes.items():
        for _ in range(10):
            best = recognize_isolated(models, _instance(rng, v, int(rng.integers(30, 70))))[0][0]
            hits += best == k
    assert hits == 30

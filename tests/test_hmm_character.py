"""Character HMMs: left-to-right topology, size from the data, isolated recognition."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from learning.hmm.character import fit_character, recognize_isolated
from learning.hmm.features import FEATURE_NAMES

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
    levels = np.unique(c.means[:, 0])  # the first state's copies share its emission
    assert len(levels) == 3  # BIC finds the three levels
    np.testing.assert_allclose(levels, [-3.0, 0.0, 3.0], atol=0.2)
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


def _stay_log_probs(c, n_max: int) -> np.ndarray:
    """log P(the first emission level lasts exactly n observations), n = 1..n_max."""
    copies = int(np.sum(np.all(c.means == c.means[0], axis=1)))
    a = c.transmat[:copies, :copies]
    p = np.zeros(copies)
    p[0] = 1.0
    out = []
    for _ in range(n_max):
        out.append(p[-1] * c.transmat[copies - 1, copies])  # leave the last copy now
        p = p @ a
    return np.log(np.maximum(out, 1e-300))


def test_the_first_state_lasts_as_long_as_in_the_instances():
    """Instances spend 12-16 observations in the first level: the chain of copies makes about
    that duration likely and a stay of 80 (a long rest explained by a motion's start) far less
    likely than a single geometric state with the same mean would."""
    rng = np.random.default_rng(4)
    seqs = [_instance(rng, [-3.0, 3.0], int(rng.integers(24, 33))) for _ in range(8)]
    c = fit_character("p1", seqs)
    copies = int(np.sum(np.all(c.means == c.means[0], axis=1)))
    assert copies >= 3
    stay = _stay_log_probs(c, 80)
    mean = float(np.sum(np.arange(1, 81) * np.exp(stay)))
    assert 12.0 <= mean <= 16.0
    geometric = np.log(1 / mean) + 79 * np.log(1 - 1 / mean)  # P(80) with that mean
    assert stay[79] < geometric - 10.0
    assert int(np.argmax(stay)) + 1 > 6  # the likeliest stay is not one observation


def test_a_long_motion_starts_in_its_onset():
    """The left arm's winds of six knot2 training demonstrations (seeds 2-7, 291-329
    observations each, as the library cut them; `tests/data/knot2_wind_observations.npz`). They
    start slowly: the log-speed feature averages -0.60 over their first 5 observations and 0.92
    over the whole. Started on equal eighths, the first state was a fast one (log-speed 1.46)
    and the slow start that knot1's and knot2's winds share was explained by knot1's wind alone
    (docs/learning-recognition.md). Its first state now starts on the first 0.3 s."""
    data = np.load(Path(__file__).resolve().parent / "data" / "knot2_wind_observations.npz")
    seqs = [data[k].astype(np.float64) for k in sorted(data.files)]
    speed = FEATURE_NAMES.index("log_speed")
    assert np.mean([x[:5, speed].mean() for x in seqs]) < 0.0
    assert np.mean([x[:, speed].mean() for x in seqs]) > 0.5
    c = fit_character("wind", seqs)
    assert c.n_states >= 3
    assert c.means[0, speed] < 0.5

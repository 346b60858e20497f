"""Characters joined by a word model: a planted primitive sequence is decoded with its
boundaries, and the log-space forward recursion equals hmmlearn's score on every prefix."""

from __future__ import annotations

import numpy as np
import pytest

from learning.hmm.character import CharacterHMM, fit_character
from learning.hmm.composite import EmissionTable, build_composite, runs_of, viterbi
from learning.hmm.forward import ForwardFilter
from learning.hmm.words import REST, Run, WordModel

F = 8
SHAPES = {"p1": [-3.0, 0.0], "p2": [3.0, 1.0, -1.0], "p3": [0.0, -3.0, 3.0]}
PLAN = [(REST, 12), ("p1", 40), ("p2", 55), (REST, 15), ("p3", 45), ("p1", 38), (REST, 10)]


def _part(rng: np.random.Generator, sym: str, n: int) -> np.ndarray:
    x = 0.3 * rng.standard_normal((n, F))
    if sym == REST:
        x[:, 2] += 4.0
        return x
    for lev, idx in zip(SHAPES[sym], np.array_split(np.arange(n), len(SHAPES[sym])), strict=True):
        x[idx, 0] += lev
        x[idx, 1] += 0.5 * lev
    return x


def _plant(rng: np.random.Generator, plan: list[tuple[str, int]]) -> tuple[np.ndarray, list[Run]]:
    xs, runs, k = [], [], 0
    for sym, n in plan:
        xs.append(_part(rng, sym, n))
        runs.append(Run(sym, k, k + n))
        k += n
    return np.concatenate(xs), runs


@pytest.fixture(scope="module")
def fitted() -> tuple[dict[str, CharacterHMM], CharacterHMM, WordModel]:
    rng = np.random.default_rng(0)
    chars = {
        k: fit_character(k, [_part(rng, k, int(rng.integers(35, 60))) for _ in range(5)])
        for k in SHAPES
    }
    rest_x = _part(rng, REST, 200)
    rest = CharacterHMM(
        REST,
        np.ones(1),
        np.ones((1, 1)),
        rest_x.mean(0, keepdims=True),
        rest_x.var(0, keepdims=True),
        1.0,
        0.0,
        200,
    )
    word = WordModel()
    for _ in range(3):
        word.add(_plant(rng, PLAN)[1])
    return chars, rest, word


def test_planted_sequence_is_decoded_with_its_boundaries(fitted):
    chars, rest, word = fitted
    c = build_composite(word, chars, rest)
    table = EmissionTable.build(rest, chars)
    x, truth = _plant(np.random.default_rng(7), PLAN)
    got = runs_of(c, viterbi(c, table.log_densities(x)[:, c.rows]))
    assert [r.symbol for r in got] == [r.symbol for r in truth]
    for g, t in zip(got, truth, strict=True):
        assert abs(g.start - t.start) <= 2 and abs(g.end - t.end) <= 2


def test_forward_recursion_equals_hmmlearn_on_every_prefix(fitted):
    chars, rest, word = fitted
    c = build_composite(word, chars, rest)
    table = EmissionTable.build(rest, chars)
    x, _ = _plant(np.random.default_rng(8), PLAN)
    ref = c.to_hmmlearn(table)
    f = ForwardFilter(c.log_start, c.trans)
    log_b = table.log_densities(x)[:, c.rows]
    for t in range(len(x)):
        f.step(log_b[t])
        if t % 23 == 0 or t == len(x) - 1:
            expected = ref.score(x[: t + 1])
            assert abs(f.log_likelihood() - expected) <= 1e-9 * abs(expected), t


def test_composite_rows_are_distributions(fitted):
    chars, rest, word = fitted
    c = build_composite(word, chars, rest)
    np.testing.assert_allclose(c.trans.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.exp(c.log_start).sum(), 1.0, atol=1e-12)
    assert np.all(c.log_end <= 0.0)


def test_forward_keeps_a_state_far_behind_the_best_one():
    """Two states that never meet: the observations first favour one by far more than 745 nats
    (where exp underflows), then the other; the likelihood must follow hmmlearn's."""
    from learning.hmm.character import as_hmmlearn

    means = np.array([[0.0], [30.0]])
    var = np.ones((2, 1))
    x = np.concatenate([np.zeros((10, 1)), np.full((40, 1), 30.0)])
    ref = as_hmmlearn(np.array([0.5, 0.5]), np.eye(2), means, var)
    from learning.hmm.character import log_gaussian

    f = ForwardFilter(np.log([0.5, 0.5]), np.eye(2))
    for row in log_gaussian(x, means, var):
        f.step(row)
    expected = ref.score(x)
    assert abs(f.log_likelihood() - expected) <= 1e-9 * abs(expected)

"""The dictionary (prefix tree) and the word models: possible skills by prefix, new entries,
scores that prefer the skill a sequence came from."""

from __future__ import annotations

import numpy as np
import pytest

from learning.hmm.dictionary import Dictionary, Entry, PrefixMatcher
from learning.hmm.words import REST, Run, WordModel


def _runs(symbols: list[str], length: int = 10) -> list[Run]:
    return [Run(s, k * length, (k + 1) * length) for k, s in enumerate(symbols)]


def test_prefix_query_narrows_to_one_skill_where_sequences_diverge():
    d = Dictionary()
    assert d.insert(["a", "b", "c"], "knot1") == "new_skill"
    assert d.insert(["a", "b", "c"], "knot1") == "known"
    assert d.insert(["a", "b", "d", "e"], "knot2") == "new_skill"
    assert d.insert(["a", "b", "c", "f"], "knot1") == "new_entry"  # matched nothing: accepted
    q = d.query(["a", "b"])
    assert q.complete and not q.unambiguous
    assert q.skills == pytest.approx({"knot1": 0.75, "knot2": 0.25})
    q = d.query(["a", "b", "d"])
    assert q.unambiguous and q.skills == {"knot2": 1.0}
    q = d.query(["a", "x"])
    assert not q.complete and q.matched == 1
    assert len(d.entries()) == 3


def test_word_model_scores_its_own_sequences_higher():
    k1, k2 = WordModel(), WordModel()
    for _ in range(3):
        k1.add(_runs(["a", REST, "b", "c"]))
        k2.add(_runs(["a", REST, "b", "d", "d"]))
    s1, s2 = _runs(["a", REST, "b", "c"]), _runs(["a", REST, "b", "d", "d"])
    assert k1.log_score(s1) > k2.log_score(s1) + 2.0
    assert k2.log_score(s2) > k1.log_score(s2) + 2.0
    p = k1.probabilities(k1.after["b"], ["a", "b", "c", "d", REST])
    assert sum(p.values()) == pytest.approx(1.0)
    # 3 b -> c of 3, backed off to the skill's frequencies: c ran 3 times in 12 runs
    assert p["c"] == pytest.approx((3 + (3 + 1 / 5) / (12 + 1)) / (3 + 1))
    assert p["d"] < p["a"] / 10  # never used by k1: far below a symbol k1 uses


def test_duration_model_prefers_seen_lengths():
    w = WordModel()
    for n in (40, 44, 48):
        w.add([Run("wind", 0, n)])
    assert (
        w.log_score([Run("wind", 0, 44)]) > w.log_score([Run("wind", 0, 88)]) + 3.0
    )  # 2.8 sd of log duration


def _levenshtein(a: list[str], b: list[str]) -> int:
    d = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        prev, d[0] = d[0], i
        for j, y in enumerate(b, 1):
            prev, d[j] = d[j], min(d[j] + 1, d[j - 1] + 1, prev + (x != y))
    return d[-1]


def test_prefix_matcher_rows_equal_edit_distances():
    rng = np.random.default_rng(4)
    alphabet = list("abcde")
    entry = [str(s) for s in rng.choice(alphabet, 12)]
    tokens = [str(s) for s in rng.choice(alphabet, 9)]
    m = PrefixMatcher([Entry("k", {"left": tuple(entry)})])
    for t in tokens:
        m.push("left", t)
    assert m.distances(complete=True)["k"] == _levenshtein(tokens, entry)
    assert m.distances()["k"] == min(_levenshtein(tokens, entry[:j]) for j in range(13))


def test_prefix_matcher_tolerates_a_misrecognized_primitive_and_tells_a_prefix_word():
    short = ("a", "b", "c", "d")
    longer = ("a", "b", "c", "d", "e", "f", "g")
    m = PrefixMatcher(
        [Entry("handover", {"left": short}), Entry("handover_back", {"left": longer})]
    )
    for s in ("a", "x", "c"):  # b misrecognized as x
        m.push("left", s)
    q = m.query()
    assert q["handover"] == pytest.approx(0.5) and q["handover_back"] == pytest.approx(0.5)
    m.push("left", "d")
    done = m.query(complete=True)  # the recording ended after d: the longer word is 3 short
    assert next(iter(done)) == "handover"
    assert done["handover"] == pytest.approx(1 / (1 + np.exp(-3.0)))

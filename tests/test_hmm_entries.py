"""Entry models: each dictionary entry's chain, stacked; equal to hmmlearn, and ambiguous while
two skills' sequences are the same."""

from __future__ import annotations

import numpy as np

from learning.hmm import entries
from learning.hmm.character import CharacterHMM, as_hmmlearn
from learning.hmm.composite import EmissionTable
from learning.hmm.entries import build_entry_bank
from learning.hmm.features import OBS_STEP
from learning.hmm.forward import ForwardFilter, logsumexp
from learning.hmm.streaming import StillTracker, still_at_observations
from learning.hmm.words import REST, Run

MEANS = {"p1": (0.0, 0.0), "p2": (3.0, 0.0), "p3": (0.0, 3.0), "p4": (3.0, 3.0)}


def _character(name: str, n_states: int) -> CharacterHMM:
    stay = 0.8
    trans = np.diag(np.full(n_states, stay)) + np.diag(np.full(n_states - 1, 1 - stay), 1)
    trans[-1, -1] = 1.0
    mean = np.asarray(MEANS[name], dtype=float)
    return CharacterHMM(
        name=name,
        startprob=np.eye(n_states)[0],
        transmat=trans,
        means=np.tile(mean, (n_states, 1)) + 0.3 * np.arange(n_states)[:, None],
        variances=np.full((n_states, 2), 0.25),
        exit_prob=0.1,
        bic=0.0,
        n_obs=100,
    )


def _model() -> tuple[dict[str, CharacterHMM], EmissionTable]:
    chars = {p: _character(p, 2 if p in ("p1", "p3") else 3) for p in MEANS}
    rest = CharacterHMM(
        name=REST,
        startprob=np.ones(1),
        transmat=np.ones((1, 1)),
        means=np.full((1, 2), 1.5),
        variances=np.full((1, 2), 9.0),
        exit_prob=1.0,
        bic=0.0,
        n_obs=100,
    )
    return chars, EmissionTable.build(rest, chars)


def _runs(symbols: list[str], length: int = 10) -> list[Run]:
    return [Run(s, i * length, (i + 1) * length) for i, s in enumerate(symbols)]


def _observations(symbols: list[str], length: int, rng: np.random.Generator) -> np.ndarray:
    return np.concatenate(
        [np.asarray(MEANS[s]) + 0.5 * rng.normal(size=(length, 2)) for s in symbols]
    )


def test_stacked_entries_equal_each_entry_alone_and_hmmlearn():
    chars, table = _model()
    seqs = {"a": _runs(["p1", "p2", REST, "p3"]), "b": _runs(["p2", "p4"])}
    bank = build_entry_bank(seqs, {"a": "k1", "b": "k2"}, chars, table)
    x = _observations(["p1", "p2", "p3"], 12, np.random.default_rng(0))
    log_b = table.log_densities(x)[:, bank.rows]
    f = ForwardFilter(bank.log_start, bank.trans)
    for row in log_b:
        f.step(row)
    assert f.log_alpha is not None
    stacked = bank.entry_log_likelihoods(f.log_alpha)
    for e in range(2):
        sl = slice(bank.bounds[e], bank.bounds[e + 1])
        trans = bank.trans[sl, sl].toarray()
        np.testing.assert_allclose(trans.sum(axis=1), 1.0, atol=1e-12)  # a proper chain
        start = np.exp(bank.log_start[sl])
        alone = ForwardFilter(bank.log_start[sl], trans)
        for row in log_b[:, sl]:
            alone.step(row)
        assert abs(alone.log_likelihood() - stacked[e]) < 1e-9 * abs(stacked[e])
        hmm = as_hmmlearn(start, trans, table.means[bank.rows[sl]], table.variances[bank.rows[sl]])
        assert abs(hmm.score(x) - stacked[e]) < 1e-9 * abs(stacked[e])
    assert stacked[0] > stacked[1] + 20  # "a" did p1, p2, p3; "b" has no p1 or p3


def test_two_skills_alike_until_their_sequences_part_stay_ambiguous_until_then():
    """Skill k1's entries go p1 p2 p3 p2, k2's p1 p2 p4 p2 (the same start, then another
    primitive): on observations of p1 p2 their entry likelihoods are equal; once p3 comes, k1
    leads. First-order counts of what follows p2 (p3 or p4, but also the end, twice as often
    in k2) would take sides on the shared start."""
    chars, table = _model()
    seqs = {
        "a1": _runs(["p1", "p2", "p3", "p2"]),
        "a2": _runs(["p1", "p2", "p3", "p2"], 12),
        "b1": _runs(["p1", "p2", "p4", "p2"]),
        "b2": _runs(["p1", "p2", "p4", "p2"], 12),
    }
    skills = {"a1": "k1", "a2": "k1", "b1": "k2", "b2": "k2"}
    bank = build_entry_bank(seqs, skills, chars, table)
    length = 10
    x = _observations(["p1", "p2", "p3", "p2"], length, np.random.default_rng(1))
    log_b = table.log_densities(x)[:, bank.rows]
    f = ForwardFilter(bank.log_start, bank.trans)
    of = {k: [e for e, s in enumerate(bank.skills) if s == k] for k in ("k1", "k2")}
    gaps = []
    for row in log_b:
        f.step(row)
        assert f.log_alpha is not None
        ll = bank.entry_log_likelihoods(f.log_alpha)
        gaps.append(logsumexp(ll[of["k1"]]) - logsumexp(ll[of["k2"]]))
    gaps_arr = np.asarray(gaps)
    assert np.abs(gaps_arr[: 2 * length - 3]).max() < 0.05, gaps_arr[: 2 * length]
    assert gaps_arr[3 * length - 1] > 10.0, gaps_arr


def test_an_entry_explains_a_retried_run_without_the_filler(monkeypatch):
    chars, table = _model()
    bank = build_entry_bank({"a": _runs(["p1", "p2", "p4"])}, {"a": "k"}, chars, table)
    rng = np.random.default_rng(2)
    once = _observations(["p1", "p2", "p4"], 12, rng)
    retried = _observations(["p1", "p2", "p1", "p2", "p2", "p4"], 12, rng)  # a pair, then one

    def score(x: np.ndarray) -> float:
        f = ForwardFilter(bank.log_start, bank.trans)
        for row in table.log_densities(x)[:, bank.rows]:
            f.step(row)
        assert f.log_alpha is not None
        return float(bank.entry_log_likelihoods(f.log_alpha, finished=True)[0])

    # per observation, the retried demonstration scores about as well as the one the entry
    # was made from: its repeats cost a few nats each, not the broad filler's emissions
    per_obs = score(retried) / len(retried)
    assert per_obs > score(once) / len(once) - 0.25
    # and far better than without repeats (the filler then explains the retries)
    monkeypatch.setattr(entries, "REPEAT_P", 0.0)
    bank = build_entry_bank({"a": _runs(["p1", "p2", "p4"])}, {"a": "k"}, chars, table)
    assert score(retried) < per_obs * len(retried) - 20.0


def test_still_tracker_streams_what_the_batch_reads_and_means_still():
    n = 1000  # samples, 2 s
    t = np.arange(n) * 0.002
    pos = np.zeros((n, 3))
    pos[:, 0] = np.where(t < 1.0, 0.0, 0.02 * (t - 1.0))  # still, then 20 mm/s along x
    pos += 2e-4 * np.random.default_rng(4).standard_normal((n, 3))  # tremor, well inside 3 mm
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    n_obs = n // OBS_STEP
    batch = still_at_observations(pos, quat, n_obs)
    tracker, stream = StillTracker(), []
    for k in range(n):
        tracker.push(pos[k], quat[k])
        if (k + 1) % OBS_STEP == 0:
            stream.append(tracker.still)
    assert stream == batch.tolist()
    t_obs = t[OBS_STEP - 1 :: OBS_STEP]
    assert not batch[t_obs < 0.19].any()  # not yet a full window
    assert batch[(t_obs > 0.2) & (t_obs < 1.0)].all()
    assert not batch[t_obs > 1.2].any()  # 4 mm in the last 0.2 s
    turned = quat.copy()  # a turn of 0.3 rad about z, in place, is not still either
    turned[500:] = [np.cos(0.15), 0.0, 0.0, np.sin(0.15)]
    turn_seen = still_at_observations(np.zeros((n, 3)), turned, n_obs)
    assert not turn_seen[50:59].any() and turn_seen[59:].all()  # windows holding the turn

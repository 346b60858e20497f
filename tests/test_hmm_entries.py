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
from learning.hmm.model import HierarchicalModel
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


def _rest() -> CharacterHMM:
    """The broad rest model (one state) of every planted table."""
    return CharacterHMM(
        name=REST,
        startprob=np.ones(1),
        transmat=np.ones((1, 1)),
        means=np.full((1, 2), 1.5),
        variances=np.full((1, 2), 9.0),
        exit_prob=1.0,
        bic=0.0,
        n_obs=100,
    )


def _gaussian_chain(
    name: str, means: list[tuple[float, float]], variances: list[float]
) -> CharacterHMM:
    """A left-to-right chain with one mean and one variance (both features) per state."""
    n = len(means)
    trans = np.diag(np.full(n, 0.8)) + np.diag(np.full(n - 1, 0.2), 1)
    trans[-1, -1] = 1.0
    return CharacterHMM(
        name=name,
        startprob=np.eye(n)[0],
        transmat=trans,
        means=np.asarray(means, dtype=float),
        variances=np.repeat(np.asarray(variances, dtype=float)[:, None], 2, axis=1),
        exit_prob=0.1,
        bic=0.0,
        n_obs=100,
    )


def _model() -> tuple[dict[str, CharacterHMM], EmissionTable]:
    chars = {p: _character(p, 2 if p in ("p1", "p3") else 3) for p in MEANS}
    return chars, EmissionTable.build(_rest(), chars)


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


def _entry_gap(bank, x: np.ndarray, table: EmissionTable, *, band: bool) -> np.ndarray:
    """Per observation, log P(o | k2's entry) - log P(o | k1's entry)."""
    f = ForwardFilter(bank.log_start, bank.trans)
    gaps = []
    for t, row in enumerate(table.log_densities(x)[:, bank.rows]):
        f.step(row + bank.time_mask(t) if band else row)
        assert f.log_alpha is not None
        ll = bank.entry_log_likelihoods(f.log_alpha)
        gaps.append(ll[1] - ll[0])
    return np.asarray(gaps)


def test_the_time_band_keeps_an_entry_from_leaping_to_a_late_run_on_a_shared_start():
    """Both skills' entries start with the hold p1 for 100 observations; k2's goes on, 150
    observations in, to p5, whose still state explains a still arm better than p1 does. On 60
    observations of that hold, k2's entry without the band skips to p5 and leads k1's by tens
    of nats on a start the two share; with the band p5 is out of reach before observation
    75 (0.5 of 150) and the two stay equal."""
    chars, _ = _model()
    # a motion's still first state, fitted in one context: sharper than the hold p1 at the
    # same place (variance 0.05 against 0.25)
    chars["p5"] = _gaussian_chain("p5", [(0.0, 0.0)], [0.05])
    table = EmissionTable.build(_rest(), chars)
    seqs = {
        "a": [Run("p1", 0, 100), Run("p2", 100, 150)],
        "b": [Run("p1", 0, 100), Run("p2", 100, 150), Run("p5", 150, 160), Run("p2", 160, 200)],
    }
    bank = build_entry_bank(seqs, {"a": "k1", "b": "k2"}, chars, table)
    p5 = np.flatnonzero(bank.symbols == "p5")
    assert (bank.earliest_obs[p5] == 75).all()
    x = 0.2 * np.random.default_rng(5).standard_normal((60, 2))  # a still arm at p1's place
    leaped = _entry_gap(bank, x, table, band=False)
    banded = _entry_gap(bank, x, table, band=True)
    assert leaped[-1] > 20.0, leaped
    assert np.abs(banded).max() < 0.5, banded
    # at the entry's own pace the band costs nothing: p1 for 100 observations, then p2
    own = np.concatenate([x, 0.2 * np.random.default_rng(6).standard_normal((40, 2))])
    own = np.concatenate(
        [own, np.asarray(MEANS["p2"]) + 0.5 * np.random.default_rng(7).normal(size=(50, 2))]
    )
    free, kept = (
        ForwardFilter(bank.log_start, bank.trans),
        ForwardFilter(bank.log_start, bank.trans),
    )
    for t, row in enumerate(table.log_densities(own)[:, bank.rows]):
        free.step(row)
        kept.step(row + bank.time_mask(t))
    assert free.log_alpha is not None and kept.log_alpha is not None
    ll_free = bank.entry_log_likelihoods(free.log_alpha)[0]
    ll_kept = bank.entry_log_likelihoods(kept.log_alpha)[0]
    assert ll_free - 0.5 < ll_kept <= ll_free + 1e-9


def test_the_still_cap_keeps_a_rest_from_telling_two_motions_onsets_apart():
    """Both skills hold (h, broad, pooled over many rests) for 100 observations, then k1 does
    m1 and k2 does m2. m1's onset is a sharp still state at the rest's place, m2's a broad one.
    On 90 observations of a still arm, from observation 50 on (the time band) k1's entry can
    explain the rest with m1's onset, 2.8 nats per observation better than the hold, and leads
    by tens of nats though nothing has moved; with the cap the onsets score at most what the
    hold does, and the two stay equal."""
    chars = {
        "h": _gaussian_chain("h", [(0.0, 0.0)], [2.0]),
        "m1": _gaussian_chain("m1", [(0.0, 0.0), (3.0, 0.0)], [0.04, 0.25]),
        "m2": _gaussian_chain("m2", [(0.0, 0.0), (3.0, 0.0)], [2.0, 0.25]),
    }
    table = EmissionTable.build(_rest(), chars)
    seqs = {
        "a": [Run("h", 0, 100), Run("m1", 100, 150)],
        "b": [Run("h", 0, 100), Run("m2", 100, 150)],
    }
    bank = build_entry_bank(seqs, {"a": "k1", "b": "k2"}, chars, table)
    hold = bank.symbols == "h"
    motion = np.isin(bank.symbols, ["m1", "m2"])
    onsets = np.asarray([table.offsets["m1"], table.offsets["m2"]])
    rule = entries.EntryEmissions.build(bank, hold, motion, onsets)
    assert rule.onset.sum() == 2 and (rule.hold_rows == [table.offsets["h"]]).all()
    x = 0.2 * np.random.default_rng(8).standard_normal((90, 2))  # an arm at rest
    log_b = table.log_densities(x)

    def gap(cap: bool) -> np.ndarray:
        f = ForwardFilter(bank.log_start, bank.trans)
        out = []
        for t, row in enumerate(log_b):
            f.step(rule(row, t, still=True, still_penalty=2.0, still_cap=cap))
            assert f.log_alpha is not None
            ll = bank.entry_log_likelihoods(f.log_alpha)
            out.append(ll[0] - ll[1])
        return np.asarray(out)

    uncapped, capped = gap(False), gap(True)
    assert np.abs(uncapped[:50]).max() < 1e-9  # m1 out of reach: the band
    assert uncapped[-1] > 20.0, uncapped
    assert np.abs(capped).max() < 0.5, capped
    # moving, the cap does not apply: m1's second state is motion evidence as before
    moving = rule(log_b[-1], 89, still=False, still_penalty=2.0)
    plain = log_b[-1][bank.rows] - 2.0 * hold
    np.testing.assert_allclose(moving, plain)


def test_onset_rows_are_a_motion_chains_first_state_and_its_copies():
    copies = _gaussian_chain(
        "m", [(0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (1.0, 0.0), (2.0, 0.0)], [0.1] * 3 + [0.2] * 2
    )
    model = HierarchicalModel(
        characters={
            "h": _gaussian_chain("h", [(0.0, 0.0), (0.5, 0.0)], [1.0, 1.0]),
            "m": copies,
            "one": _gaussian_chain("one", [(1.0, 1.0)], [0.5]),
        },
        rest=_rest(),
        holds={"h": (True, True, False)},
    )
    offsets = model.table.offsets
    assert model.onset_rows().tolist() == [offsets["m"], offsets["m"] + 1, offsets["m"] + 2]


def _final_skill_log_likelihoods(bank, x: np.ndarray, table: EmissionTable) -> dict[str, float]:
    f = ForwardFilter(bank.log_start, bank.trans)
    for row in table.log_densities(x)[:, bank.rows]:
        f.step(row)
    assert f.log_alpha is not None
    return bank.skill_log_likelihoods(f.log_alpha)


def test_crossed_entries_explain_one_entrys_start_with_anothers_end():
    """Skill k1's entries go p1 p2 p3 p1 and p4 p2 p3 p4; k2's one entry p1 p2 p3 p4. On
    observations of p1 p2 p3 p4 (the start of one k1 entry, the end of the other) k1's entries,
    crossed after their shared p2 p3, explain them about as well as k2's entry that did it all;
    each k1 entry on its own (cross_p 0) misses a whole primitive. The union of k1's entries is
    one HMM, and hmmlearn scores it the same."""
    chars, table = _model()
    seqs = {
        "a": _runs(["p1", "p2", "p3", "p1"]),
        "b": _runs(["p4", "p2", "p3", "p4"]),
        "c": _runs(["p1", "p2", "p3", "p4"]),
    }
    skills = {"a": "k1", "b": "k1", "c": "k2"}
    x = _observations(["p1", "p2", "p3", "p4"], 10, np.random.default_rng(2))
    crossed_bank = build_entry_bank(seqs, skills, chars, table)
    crossed = _final_skill_log_likelihoods(crossed_bank, x, table)
    alone = _final_skill_log_likelihoods(
        build_entry_bank(seqs, skills, chars, table, cross_p=0.0), x, table
    )
    assert alone["k1"] < alone["k2"] - 20
    assert crossed["k1"] > crossed["k2"] - 5
    assert abs(crossed["k2"] - alone["k2"]) < 1e-9 * abs(alone["k2"])  # nothing to cross to
    states = crossed_bank.skill_states["k1"]
    trans = crossed_bank.trans[states][:, states].toarray()
    np.testing.assert_allclose(trans.sum(axis=1), 1.0, atol=1e-12)  # crossings stay in k1
    start = np.exp(crossed_bank.log_start[states]) / 2  # each of the two entries' starts sum to 1
    hmm = as_hmmlearn(
        start,
        trans,
        table.means[crossed_bank.rows[states]],
        table.variances[crossed_bank.rows[states]],
    )
    assert abs(hmm.score(x) - crossed["k1"]) < 1e-9 * abs(crossed["k1"])

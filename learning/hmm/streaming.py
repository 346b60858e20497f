"""On-line recognition: one 500 Hz sample at a time, no rescoring of the prefix.

Per arm, `CausalFeatures` turns samples into an observation every `OBS_STEP` samples; each
observation's log densities are computed once for the whole emission table, then every forward
filter advances by one step (`learning/hmm/forward.py`):

- one filter per (skill, arm) on the skill's composite: log P(o_1..o_t | skill, arm);
- one filter per arm on the pooled composite: the primitive posterior P(primitive_t | o_1..o_t);
- one filter per arm on the stacked entry models (`learning/hmm/entries.py`, the entries of a
  skill crossed): log P(o_1..o_t | skill, arm) for every skill, with three rules
  (`EntryEmissions`): the still
  penalty (`STILL_PENALTY`: a motion character's states cost more while the arm holds still, a
  hold's while it moves), the still cap (`STILL_CAP`) and the time band (`EntryBank.earliest_obs`:
  a unit is not reached long before its run began in its demonstration).

Primitives are recognized when their run on the pooled filter is over, and pushed to the
dictionary's `PrefixMatcher`; the skill posterior (`skill_posterior`) combines its edit
distances with the entry models' likelihoods. The skill filters (first-order word models) give
`word_posterior`: P(k | o) proportional to exp(w sum over arms of
log P(o_arm | k)), uniform prior, `finished=True` adding each composite's end probabilities.
w is `EVIDENCE_WEIGHT`, which also weighs the entry models' log-likelihoods in
`skill_posterior`. It is 0.5: observations are 20 ms apart, and their features are low-passed
over 40 ms and windowed over 8 chain-code steps, so neighbours are far from independent and the
textbook posterior (w = 1) is overconfident. On identical twin prefixes of knot1 and knot2
(bench/recognition.py, the same models) w = 1 let transients of 2-3 nats make the posterior
sure before the twins differ in 3 of 8 held-out knots (final corpus) and 1 of 8 (before
corpus); w = 0.5 in 1 and 0 of 8. Skill first and the lag after the first difference stayed
the same. w = 0.3 gave the same figures as 0.5 on the final corpus. w = 0.1 was tried while
the first-order filters ranked the skills, and did worse.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from learning.hmm.dictionary import TAU, DictionaryQuery, PrefixMatcher
from learning.hmm.entries import EntryEmissions
from learning.hmm.features import OBS_STEP, CausalFeatures
from learning.hmm.forward import ForwardFilter
from learning.hmm.model import HierarchicalModel
from learning.hmm.stream_kernels import still_window, warm_up
from learning.hmm.words import REST
from learning.library import MAX_HOLD_TURN_RAD, MIN_EXTENT_M

EVIDENCE_WEIGHT = 0.5  # weight of the log-likelihoods in the posteriors (module docstring)
# Weight of the skill filters' log-likelihood beside the dictionary's edit distance in
# `skill_posterior`, chosen on validation demonstrations (trained on seeds 0-5 of every task,
# validated on seeds 6-7): 0 -> 5 of 8 first, 0.001-0.1 -> 6 of 8, 1 -> 8 of 8.
WORD_WEIGHT = 1.0
# Log-likelihood cost per observation, in the entry models only, of a motion character's state
# while the arm has held still (`StillTracker`) and of a hold character's while it has not: the
# streaming analogue of the decoder's hold rule (learning/hmm/recognize.py), which has the
# library's pieces and this recognizer has not. Without it an entry could skip ahead into a
# motion's near-still states, which fit a hold far better than the hold character pooled over
# hundreds of instances: the knot twins of seed 11 were sure of knot2 from 2.68 s on identical
# data. Chosen on the final corpus (bench/recognition.py --load, the same model): 0 -> not
# sure while identical 75 %; 2 -> 100 % (the corpus before: 100 % either way), the knot
# figures otherwise the same or better; 5 and 20 lost knots unambiguous within 1 s (50 ->
# 37.5 %).
STILL_PENALTY = 2.0
# While an arm holds still, a motion's onset (its first state and copies,
# `HierarchicalModel.onset_rows`) explains it no better than the best hold of that arm's
# entries (before the still penalty): a rest is evidence of a hold, not of which motion comes
# next. Without it the knot twins of seed 6 were sure of knot1 on identical data, 6 ms before
# they differed: the left's rest before the wind fitted knot1's wind onset 2.8 nats per
# observation better than knot2's (docs/learning-recognition.md, "The time band and the still
# cap").
STILL_CAP = True
STILL_WINDOW = 100  # samples (0.2 s at 500 Hz) over which an arm must have held still
UNAMBIGUOUS_P = 0.95  # the best skill's posterior at which the match is unambiguous
MIN_TOKEN_OBS = 5  # observations a primitive must lead the pooled filter to count as recognized


@dataclass(frozen=True)
class ArmSample:
    """One arm's sample: pos (3,) m, quat (4,) wxyz, force (3,) N, grip jaw opening."""

    pos: npt.ArrayLike
    quat: npt.ArrayLike
    force: npt.ArrayLike
    grip: float


def _still(pos: np.ndarray, quat: np.ndarray, oldest: int = 0) -> bool:
    """Samples (K, 3) m and (K, 4) wxyz are still as a library hold is (`is_still`): the tip
    within a `MIN_EXTENT_M` box, the tool turned less than `MAX_HOLD_TURN_RAD` from the
    sample at index `oldest` (`stream_kernels.still_window`)."""
    return bool(still_window(pos, quat, oldest, MIN_EXTENT_M, MAX_HOLD_TURN_RAD))


class StillTracker:
    """Whether one arm has held still over its last `STILL_WINDOW` samples, one sample at a
    time (False until it has that many). The samples go into a ring buffer: nothing is
    allocated per sample, and the box needs no order, the turn only the oldest sample first."""

    def __init__(self) -> None:
        self._pos = np.zeros((STILL_WINDOW, 3))
        self._quat = np.zeros((STILL_WINDOW, 4))
        self._n = 0

    def push(self, pos: npt.ArrayLike, quat: npt.ArrayLike) -> None:
        k = self._n % STILL_WINDOW
        self._pos[k] = pos
        self._quat[k] = quat
        self._n += 1

    @property
    def still(self) -> bool:
        if self._n < STILL_WINDOW:
            return False
        return _still(self._pos, self._quat, self._n % STILL_WINDOW)


def still_at_observations(pos: npt.ArrayLike, quat: npt.ArrayLike, n_obs: int) -> np.ndarray:
    """(n_obs,) `StillTracker.still` at the last sample of each observation (samples (N, 3) m
    and (N, 4) wxyz; an observation is `OBS_STEP` samples), as the streaming recognizer sees
    it."""
    p = np.ascontiguousarray(pos, dtype=np.float64)
    q = np.ascontiguousarray(quat, dtype=np.float64)
    out = np.zeros(n_obs, dtype=bool)
    for i in range(n_obs):
        j = (i + 1) * OBS_STEP  # one past the observation's last sample
        if j >= STILL_WINDOW:
            out[i] = _still(p[j - STILL_WINDOW : j], q[j - STILL_WINDOW : j])
    return out


class StreamingRecognizer:
    """Skill and primitive posteriors updated per sample (module docstring)."""

    def __init__(
        self,
        model: HierarchicalModel,
        *,
        evidence_weight: float = EVIDENCE_WEIGHT,
        still_penalty: float = STILL_PENALTY,
        still_cap: bool = STILL_CAP,
        time_band: bool = True,
    ):
        """Args: model; evidence_weight, still_penalty, still_cap (module docstring);
        time_band: keep each entry unit to the observations from its
        `EntryBank.earliest_obs` on."""
        self.model = model
        self.weight = evidence_weight
        self.still_penalty = still_penalty
        self.still_cap = still_cap
        self.time_band = time_band
        self.table = model.table
        self.skills = model.skills
        self.arms = model.arms
        self.features = {a: CausalFeatures() for a in self.arms}
        self.composites = {
            (k, a): model.composite(k, a)
            for k in self.skills
            for a in self.arms
            if a in model.words[k]
        }
        self.filters = {
            key: ForwardFilter(c.log_start, c.trans) for key, c in self.composites.items()
        }
        self.pooled = {a: model.composite(None, a) for a in self.arms}
        self.pooled_filters = {
            a: ForwardFilter(c.log_start, c.trans) for a, c in self.pooled.items()
        }
        self.banks = {a: model.entry_bank(a) for a in self.arms}
        self.bank_filters = {a: ForwardFilter(b.log_start, b.trans) for a, b in self.banks.items()}
        self._symbols = {a: c.symbols for a, c in self.pooled.items()}
        self._lead = {a: (REST, 0) for a in self.arms}
        self._run = {a: REST for a in self.arms}  # the confirmed run going on
        self.recognized: list[str] = []  # arm-tagged primitive symbols, in order
        self.matcher = PrefixMatcher(model.entries())
        self.t_obs = 0
        self.trackers = {a: StillTracker() for a in self.arms}
        onsets = model.onset_rows()
        self._bank_emissions = {
            a: EntryEmissions.build(b, *model.state_kinds(b.symbols), onsets)
            for a, b in self.banks.items()
        }
        warm_up()

    def push(self, samples: Mapping[str, ArmSample]) -> bool:
        """Take one sample per arm; True when it completed an observation."""
        obs = {}
        for arm in self.arms:
            s = samples[arm]
            self.trackers[arm].push(s.pos, s.quat)
            o = self.features[arm].push(s.pos, s.quat, s.force, s.grip)
            if o is not None:
                obs[arm] = o
        if not obs:
            return False
        self.step(
            {a: self.table.log_densities(x) for a, x in obs.items()},
            {a: self.trackers[a].still for a in obs},
        )
        return True

    def step(
        self, log_b: Mapping[str, np.ndarray], still: Mapping[str, bool] | None = None
    ) -> None:
        """Advance every filter by one observation given the table's log densities per arm and
        whether each arm has held still (`StillTracker`; None: not known, no penalty)."""
        for (_, arm), f in self.filters.items():
            f.step(log_b[arm][self.composites[(_, arm)].rows])
        for arm, f in self.bank_filters.items():
            f.step(
                self._bank_emissions[arm](
                    log_b[arm],
                    self.t_obs,
                    still=None if still is None else still[arm],
                    still_penalty=self.still_penalty,
                    still_cap=self.still_cap,
                    time_band=self.time_band,
                )
            )
        for arm, f in self.pooled_filters.items():
            f.step(log_b[arm][self.pooled[arm].rows])
            self._track(arm, f)
        self.t_obs += 1

    def _track(self, arm: str, f: ForwardFilter) -> None:
        """A run is confirmed when one symbol has led the pooled posterior for `MIN_TOKEN_OBS`
        observations; a primitive is recognized when its run is over (the next run is
        confirmed), not when it starts: how a primitive goes on is what tells similar
        primitives apart (a 1.4-turn wind from a 2.1-turn one)."""
        post = f.posterior()
        best = str(self._symbols[arm][int(np.argmax(post))])
        lead, n = self._lead[arm]
        n = n + 1 if best == lead else 1
        self._lead[arm] = (best, n)
        if n == MIN_TOKEN_OBS and best != self._run[arm]:
            self._commit(arm)
            self._run[arm] = best

    def _commit(self, arm: str) -> None:
        run = self._run[arm]
        if run != REST:
            self.recognized.append(f"{arm}:{run}")
            self.matcher.push(arm, run)

    def finish(self) -> None:
        """The recording is over: the runs going on are complete."""
        for arm in self.arms:
            self._commit(arm)
            self._run[arm] = REST

    def log_likelihoods(self, *, finished: bool = False) -> dict[str, float]:
        """Skill -> sum over arms of log P(o_arm | skill) (with end probabilities if finished)."""
        out = {}
        for k in self.skills:
            total = 0.0
            for a in self.arms:
                if (k, a) not in self.filters:
                    total += -np.inf
                    continue
                c = self.composites[(k, a)]
                total += self.filters[(k, a)].log_likelihood(c.log_end if finished else None)
            out[k] = total
        return out

    def entry_log_likelihoods(self, *, finished: bool = False) -> dict[str, float]:
        """Skill -> sum over the arms of log P(o_arm | skill) under the skill's crossed entry
        models (`EntryBank.skill_log_likelihoods`, `learning/hmm/entries.py`; with end
        probabilities if finished). A skill without an entry on some arm gets -inf."""
        total = dict.fromkeys(self.skills, 0.0)
        for arm, bank in self.banks.items():
            f = self.bank_filters[arm]
            if f.log_alpha is None:
                continue
            ll = bank.skill_log_likelihoods(f.log_alpha, finished=finished)
            for k in self.skills:
                total[k] += ll.get(k, float("-inf"))
        return total

    def skill_posterior(self, *, finished: bool = False) -> dict[str, float]:
        """Skill -> probability, best first, proportional to exp(-d_k / TAU + WORD_WEIGHT
        (log P(o | k) - max)): d_k the dictionary's edit distance for the primitives recognized
        so far (`PrefixMatcher`; whole entries when `finished`, after `finish`), log P(o | k)
        the entry models' likelihood (`entry_log_likelihoods`, with end probabilities when
        `finished`)."""
        d = self.matcher.distances(complete=finished)
        ll = self.entry_log_likelihoods(finished=finished)
        top = max(ll.values())
        return self._ranked(
            [-d.get(k, 0.0) / TAU + WORD_WEIGHT * self.weight * (ll[k] - top) for k in self.skills]
        )

    def word_posterior(self, *, finished: bool = False) -> dict[str, float]:
        """Skill -> posterior of the skill composites' forward filters (first-order word
        models) alone, best first."""
        ll = self.log_likelihoods(finished=finished)
        return self._ranked([self.weight * ll[k] for k in self.skills])

    def _ranked(self, log_scores: list[float]) -> dict[str, float]:
        """Skill -> probability proportional to exp(score), one score per skill in `skills`
        order, best first."""
        v = np.asarray(log_scores, dtype=np.float64)
        p = np.exp(v - np.max(v))
        p /= p.sum()
        order = np.argsort(-p, kind="stable")
        return {self.skills[i]: float(p[i]) for i in order}

    def primitive_posterior(self, arm: str) -> dict[str, float]:
        """Primitive symbol (or rest) -> P(current | observations so far) on one arm."""
        post = self.pooled_filters[arm].posterior()
        out: dict[str, float] = {}
        for s, q in zip(self._symbols[arm], post, strict=True):
            out[str(s)] = out.get(str(s), 0.0) + float(q)
        return out

    def dictionary(self) -> DictionaryQuery:
        """The dictionary's answer for the primitives recognized so far."""
        return self.model.dictionary.query(self.recognized)

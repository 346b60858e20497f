"""Recognition of a whole demonstration: primitive sequence, skill ranking, unambiguous time.

- Primitives: per arm, Viterbi over the pooled composite (every character joined by the
  primitive transition model of all skills), finished recordings weighted by the end
  probabilities; the runs of the path are the primitives with their boundaries. Hold rule:
  the demonstration is cut where the library cuts it into pieces
  (`learning.library.piece_cuts`: pauses and gripper events); a piece that is still
  (`learning.library.is_still`: the tip within 3 mm, the tool turning under 10 degrees) is the
  hold primitive of its gripper states and load (`HierarchicalModel.hold_symbols`), as the
  library defines a hold. Viterbi keeps hold characters to the still pieces and motion
  characters to the others (`OFF_PIECE_LOG_PENALTY`), each still piece is named whole as its
  hold, and the runs elsewhere keep their primitives. A hold is stillness and a gripper state,
  not a shape: the per-sample features see a hold and a slow creep of a few millimetres alike,
  and a run often reaches into the hold beside it (before the rule, most decoding errors on
  the scripted demonstrations were holds).
- Skills: the streaming recognizer (`learning/hmm/streaming.py`) runs over the observations;
  the ranking is its skill posterior at the end (the dictionary's match of the whole
  recognized sequence with the skill filters' likelihoods, end probabilities included). Beside
  it: the skill filters' posterior alone (`word_skills`) and the word models' scores of the
  decoded runs (`word_log_scores`).
- Unambiguous time: the earliest observation time from which the on-line posterior's best skill
  is the final one with probability >= `UNAMBIGUOUS_P` at every later observation (None if the
  final best skill never stays that sure).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from learning.hmm.composite import runs_of, viterbi
from learning.hmm.features import arm_observations
from learning.hmm.model import HierarchicalModel
from learning.hmm.streaming import (
    EVIDENCE_WEIGHT,
    STILL_CAP,
    UNAMBIGUOUS_P,
    StreamingRecognizer,
    still_at_observations,
)
from learning.hmm.words import REST, Run
from learning.library import closed_jaws, hold_state, piece_cuts

if TYPE_CHECKING:
    from learning.library import Demonstration

# Log-likelihood cost per observation of a state off its kind of piece (a hold character in a
# moving piece, a motion character in a still one): large against the 5-50 nats that the
# states of one observation differ by, finite so that a path always exists.
OFF_PIECE_LOG_PENALTY = 1e3


@dataclass(frozen=True)
class PrimitiveSpan:
    """A recognized primitive: its symbol, the arm, start and end times (s)."""

    name: str
    arm: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class Recognition:
    """Result of `recognize`.

    Attributes:
        primitives: spans of both arms ordered by start time.
        skills: (skill, probability), best first.
        unambiguous_at_s: module docstring; None if never.
        t: (T,) observation times, s.
        trace: (T, K) on-line skill posteriors, columns in `skill_names` order.
        skill_names: the K skills.
        word_skills: (skill, probability) of the skill composites' forward filters (first-order
            word models, with end probabilities), best first.
        word_log_scores: skill -> log P(decoded runs | its word models), best first.
    """

    primitives: list[PrimitiveSpan]
    skills: list[tuple[str, float]]
    unambiguous_at_s: float | None
    t: np.ndarray
    trace: np.ndarray
    skill_names: list[str]
    word_skills: list[tuple[str, float]]
    word_log_scores: dict[str, float]

    def to_json(self) -> dict[str, object]:
        """The `workcell recognize --json` contract."""
        return {
            "primitives": [
                {"name": p.name, "start_s": p.start_s, "end_s": p.end_s} for p in self.primitives
            ],
            "skills": [{"name": k, "probability": q} for k, q in self.skills],
            "unambiguous_at_s": self.unambiguous_at_s,
        }


def decode_runs(
    model: HierarchicalModel, demo: Demonstration, pieces: StillPieces | None = None
) -> dict[str, tuple[np.ndarray, list[Run]]]:
    """Arm -> (observation times (T,) s, runs of the Viterbi path over the pooled composite).

    The path keeps to the library's pieces (`StillPieces`): inside a still piece only rest
    and the hold characters, elsewhere only rest and the motion characters (each other state
    costs `OFF_PIECE_LOG_PENALTY` per observation, so a path always exists)."""
    pieces = pieces or StillPieces(model, demo)
    out = {}
    for arm in model.arms:
        a = demo.arms[arm]
        o = arm_observations(demo.t, a.pos, a.quat, a.force, a.grip)
        if len(o.t) == 0:
            continue
        c = model.composite(None, arm)
        log_b = model.table.log_densities(o.x)[:, c.rows]
        in_hold = pieces.inside(arm, o.t)
        is_hold, is_motion = model.state_kinds(c.symbols)
        log_b[np.ix_(~in_hold, is_hold)] -= OFF_PIECE_LOG_PENALTY
        log_b[np.ix_(in_hold, is_motion)] -= OFF_PIECE_LOG_PENALTY
        out[arm] = (o.t, runs_of(c, viterbi(c, log_b)))
    return out


class HoldReader:
    """The hold rule (module docstring) on one demonstration: which hold primitive a stretch of
    an arm is. The gripper states' closed levels and the model's holds are read once."""

    def __init__(self, model: HierarchicalModel, demo: Demonstration) -> None:
        self.demo = demo
        self.t = np.asarray(demo.t, dtype=np.float64)
        self.symbols = model.hold_symbols()
        self._closed = {arm: closed_jaws(self.t, a.grip) for arm, a in demo.arms.items()}

    def hold(self, arm: str, t0: float, t1: float) -> str | None:
        """The hold primitive that samples t0..t1 s of `arm` are, or None when they move or
        no hold has their gripper states."""
        i0 = int(np.searchsorted(self.t, t0))
        i1 = min(int(np.searchsorted(self.t, t1)), len(self.t) - 1)
        state = hold_state(self.t, self.demo.arms[arm], self._closed[arm], i0, i1)
        return None if state is None else self.symbols.get(state)


class StillPieces:
    """The library's pieces of one demonstration (`learning.library.piece_cuts`) that are
    holds, per arm, with their hold primitives (`HoldReader`)."""

    def __init__(self, model: HierarchicalModel, demo: Demonstration) -> None:
        self.holds = HoldReader(model, demo)
        self.cuts = piece_cuts(demo) if self.holds.symbols else np.zeros(0)
        pairs = list(zip(self.cuts[:-1], self.cuts[1:], strict=True))
        self.spans = {
            arm: [
                (float(c0), float(c1), h) for c0, c1 in pairs if (h := self.holds.hold(arm, c0, c1))
            ]
            for arm in demo.arms
        }

    def hold_over(self, arm: str, t0: float, t1: float) -> str | None:
        """The hold primitive of the still piece holding t0..t1 s of `arm`, or None."""
        return next((h for c0, c1, h in self.spans[arm] if c0 <= t0 and t1 <= c1), None)

    def inside(self, arm: str, t: np.ndarray) -> np.ndarray:
        """(len(t),) True at the times (s) inside a still piece of `arm`."""
        out = np.zeros(len(t), dtype=bool)
        for c0, c1, _ in self.spans[arm]:
            out |= (t > c0) & (t <= c1)
        return out


def _spans(
    model: HierarchicalModel,
    demo: Demonstration,
    decoded: dict[str, tuple[np.ndarray, list[Run]]],
    pieces: StillPieces,
) -> list[PrimitiveSpan]:
    """The decoded runs as spans, after the hold rule (module docstring)."""
    spans: list[PrimitiveSpan] = []
    last_run = (-1, "")  # (run index, arm) of the last span
    cuts = pieces.cuts
    for arm, (t, runs) in decoded.items():
        for k, r in enumerate(runs):
            t0 = float(demo.t[0] if r.start == 0 else t[r.start - 1])
            t1 = float(t[r.end - 1])
            edges = [t0, *cuts[(cuts > t0) & (cuts < t1)].tolist(), t1]
            for p0, p1 in zip(edges[:-1], edges[1:], strict=True):
                hold = pieces.hold_over(arm, p0, p1)
                name = hold or r.symbol
                if name == REST or (hold is None and name in model.holds):
                    continue  # a hold only where the library's piece is still
                last = spans[-1] if spans else None
                joins = (
                    last is not None
                    and (last.arm, last.name, last.end_s) == (arm, name, p0)
                    and (last_run == (k, arm) or name in model.holds)
                )
                if last is not None and joins:
                    # the same run's parts, or one hold that two runs shared
                    spans[-1] = PrimitiveSpan(name, arm, last.start_s, p1)
                else:
                    spans.append(PrimitiveSpan(name, arm, p0, p1))
                last_run = (k, arm)
    return sorted(spans, key=lambda s: (s.start_s, s.arm))


def decode_primitives(model: HierarchicalModel, demo: Demonstration) -> list[PrimitiveSpan]:
    """Viterbi decoding of both arms into primitive spans with the hold rule, ordered by
    start."""
    pieces = StillPieces(model, demo)
    return _spans(model, demo, decode_runs(model, demo, pieces), pieces)


def word_scores(model: HierarchicalModel, runs: dict[str, list[Run]]) -> dict[str, float]:
    """Skill -> sum over arms of its word model's log P(decoded runs), transitions and
    durations, best first."""
    out = {
        k: float(sum(w[a].log_score(r) for a, r in runs.items() if a in w))
        for k, w in model.words.items()
    }
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def unambiguous_time(t: np.ndarray, trace: np.ndarray, best: int) -> float | None:
    """Earliest t from which column `best` of trace (T, K) stays >= `UNAMBIGUOUS_P`."""
    sure = trace[:, best] >= UNAMBIGUOUS_P
    if not len(sure) or not sure[-1]:
        return None
    k = len(sure) - 1
    while k > 0 and sure[k - 1]:
        k -= 1
    return float(t[k])


def recognize(
    model: HierarchicalModel,
    demo: Demonstration,
    *,
    evidence_weight: float = EVIDENCE_WEIGHT,
    still_cap: bool = STILL_CAP,
    time_band: bool = True,
) -> Recognition:
    """Recognize a demonstration (labels are never read: only `demo.t` and `demo.arms`);
    evidence_weight, still_cap and time_band as in `StreamingRecognizer`."""
    rec = StreamingRecognizer(
        model, evidence_weight=evidence_weight, still_cap=still_cap, time_band=time_band
    )
    obs = {
        a: arm_observations(demo.t, x.pos, x.quat, x.force, x.grip) for a, x in demo.arms.items()
    }
    n = min(len(obs[a].t) for a in rec.arms)
    dens = {a: model.table.log_densities(obs[a].x[:n]) for a in rec.arms}
    names = rec.skills
    trace = np.zeros((n, len(names)))
    still = {a: still_at_observations(demo.arms[a].pos, demo.arms[a].quat, n) for a in rec.arms}
    for i in range(n):
        rec.step({a: d[i] for a, d in dens.items()}, {a: bool(v[i]) for a, v in still.items()})
        post = rec.skill_posterior()
        trace[i] = [post[k] for k in names]
    rec.finish()
    final = rec.skill_posterior(finished=True)
    words = rec.word_posterior(finished=True)
    pieces = StillPieces(model, demo)
    decoded = decode_runs(model, demo, pieces)
    t = obs[rec.arms[0]].t[:n]
    best = names.index(next(iter(final)))
    trace_final = trace.copy()
    if n:
        trace_final[-1] = [final[k] for k in names]
    return Recognition(
        primitives=_spans(model, demo, decoded, pieces),
        skills=list(final.items()),
        unambiguous_at_s=unambiguous_time(t, trace_final, best),
        t=t,
        trace=trace_final,
        skill_names=names,
        word_skills=list(words.items()),
        word_log_scores=word_scores(model, {a: r for a, (_, r) in decoded.items()}),
    )

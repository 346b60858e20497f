"""Entry models: every dictionary entry as its own HMM, the characters in the entry's order.

A dictionary entry is one kept demonstration's run sequence on one arm
(`HierarchicalModel.sequences`). Its model is a left-to-right chain of units, one per run:
the character of a primitive run (its fitted states and transitions), or one rest state for a
rest run, staying with 1 - 1 / (the run's length in observations). A unit's exit goes to the
next unit with probability 1 - `FILLER_P` - `SKIP_P` - `REPEAT_P`, to the unit after it with
`SKIP_P` (a primitive this demonstration did and another does not), back to its own start or
to the previous unit's with `REPEAT_P` / 2 each (a retried action, alone or with the one
before it), or to a filler state with `FILLER_P` (the broad rest model, for what another
demonstration does in between), which leaves to the next unit. An opening filler may precede
the first unit; a trailing filler, which never leaves, follows the last.

A unit cannot be reached before `EARLIEST_FRACTION` of the time at which its run started in
the entry's demonstration (`EntryBank.earliest_obs`; a global slope constraint, as the
Sakoe-Chiba and Itakura bands of dynamic time warping): an operator may be faster than the
demonstration an entry was made from, but not more than twice as fast. Without it, an entry's
mass passed the geometric stays and skips of ten runs within 2.7 s and sat in the still first
state of a run that began 22.9 s into its demonstration, which explained a holding arm better
than the hold did, and the knot twins were sure of one knot while identical
(`docs/learning-recognition.md`, "The time band and the still cap").

Unlike the first-order word models, an entry model remembers where in the sequence it is, so
two skills whose demonstrations start with the same primitives explain that start with the
same likelihood, until their sequences part (`docs/learning-recognition.md`: the first-order
models counted what follows a primitive over the whole of each skill, and took sides on
identical prefixes).

The entries of one skill are crossed (`CROSS_P`): a unit's exit may go on, instead of to the
next unit of its own entry, to the same next primitive in another entry of the skill that has
the same two primitives there, and continue as that entry does. An operator may wind as one
demonstration did and strip as another. Without the crossings each entry had to explain the
whole recording, and a knot1 tied at its first take, 3501 nats more likely under knot1's entries
than under knot2's at 20 s, ended 746 nats less likely (`docs/learning-recognition.md`,
"The entries of a skill cross"). A skill's likelihood on one arm is the probability of that
arm's observations under the union of its entries, started in each with the same probability
(the mean over its entries, where no crossing joins them); the arms are independent given the
skill (`skill_log_likelihoods`).

All entries of one arm are stacked in one sparse transition matrix, block-diagonal but for the
crossings (which stay within a skill), so one `ForwardFilter` advances them all.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from learning.hmm.composite import END_WHILE_MOVING, EmissionTable
from learning.hmm.exceptions import HMMError
from learning.hmm.forward import logsumexp
from learning.hmm.words import REST, Run

if TYPE_CHECKING:
    from learning.hmm.character import CharacterHMM

FILLER_P = 0.05  # probability of an unexplained stretch between two runs of an entry
FILLER_MEAN_OBS = 25.0  # mean length of such a stretch, observations (0.5 s at 50 Hz)
SKIP_P = 0.05  # probability of leaving out the next run of an entry
# Probability of doing a run again (half: the same run, half: the one before it with it): an
# operator retries what failed, and another demonstration retries more often. Without it a
# demonstration with more retries than every entry of its skill was explained by the trailing
# filler, hundreds of nats below an entry of another skill that happened to have as many
# retries. 0.05 chosen on the final corpus (bench/recognition.py, the same model): 0.02, 0.05
# and 0.1 gave the same figures; knots unambiguous within 1 s of the divergence 37.5 -> 50 %
# on both corpora (knot1_seed0008, three tail-grasp retries, from 28.7 s to 4.98 s).
REPEAT_P = 0.05
# Earliest time at which an entry's unit may be occupied, as a fraction of its run's start in
# the entry's demonstration (module docstring). The scripted operators' overall speed is 0.7-1.3
# times the nominal (durations divided by it), so one demonstration reaches a run at no less
# than 0.7 / 1.3 = 0.54 of the time another does, before per-primitive jitter and pauses;
# 0.5 leaves room for a faster operator and blocks the leaks (bench/recognition.py figures in
# docs/learning-recognition.md).
EARLIEST_FRACTION = 0.5
# Probability that a unit's exit crosses to another entry of the same skill (module docstring),
# shared among the units it may cross to: those of another entry of the skill with the same
# primitive (or rest) and after the same one as the unit's own next unit. Where there is none
# it goes on in its own entry. 0.1 on the December 24 afternoon corpus (bench/recognition.py
# --folds 3): skill first 93.8 -> 97.9 %, staying sure within 1 s of the first difference
# 83.3 -> 91.7 %, the other figures the same.
CROSS_P = 0.1


@dataclass(frozen=True)
class EntryBank:
    """The entry models of one arm, stacked.

    Attributes:
        demos: (E,) the demonstration of each entry.
        skills: (E,) its skill.
        symbols: (S,) each state's primitive symbol or `REST` (fillers included).
        rows: (S,) each state's row of the emission table.
        bounds: (E + 1,) entry e's states are bounds[e]:bounds[e + 1].
        log_start: (S,) log start probabilities (each entry's sum to 1).
        trans: (S, S) sparse transitions (rows sum to 1).
        log_end: (S,) log probability that a finished recording ends in each state.
        earliest_obs: (S,) the first observation (0-based) at which each state may be
            occupied (`EARLIEST_FRACTION` of its run's start; 0 for the opening filler).
        skill_states: skill -> the states of its entries (crossings stay among them).
    """

    demos: tuple[str, ...]
    skills: tuple[str, ...]
    symbols: np.ndarray
    rows: np.ndarray
    bounds: np.ndarray
    log_start: np.ndarray
    trans: sp.csr_matrix
    log_end: np.ndarray
    earliest_obs: np.ndarray
    skill_states: dict[str, np.ndarray]

    @property
    def n_states(self) -> int:
        return len(self.rows)

    def time_mask(self, t_obs: int) -> np.ndarray:
        """(S,) 0 for the states that may be occupied at observation t_obs (0-based), -inf for
        the others: added to the log emissions of that observation."""
        return np.where(self.earliest_obs > t_obs, -np.inf, 0.0)

    def entry_log_likelihoods(self, log_alpha: np.ndarray, *, finished: bool = False) -> np.ndarray:
        """(E,) log of the forward mass in each entry's states, from the forward variables (S,)
        of the stacked model (with the end probabilities when `finished`): log P(o_1..o_t |
        entry) for an entry that no crossing joins to another (the only one of its skill, or
        `cross_p` 0)."""
        la = log_alpha + self.log_end if finished else log_alpha
        starts = self.bounds[:-1]
        top = np.maximum.reduceat(la, starts)
        shift = np.where(np.isfinite(top), top, 0.0)
        seg = np.repeat(np.arange(len(starts)), np.diff(self.bounds))
        with np.errstate(divide="ignore"):
            return shift + np.log(np.add.reduceat(np.exp(la - shift[seg]), starts))

    def skill_log_likelihoods(
        self, log_alpha: np.ndarray, *, finished: bool = False
    ) -> dict[str, float]:
        """Skill -> log P(o_1..o_t | skill) on this arm, from the forward variables (S,) of the
        stacked model (with the end probabilities when `finished`): the mass in the states of
        the skill's entries over their number, each entry's start summing to 1."""
        la = log_alpha + self.log_end if finished else log_alpha
        return {
            k: logsumexp(la[states]) - self._log_entries[k]
            for k, states in self.skill_states.items()
        }

    @cached_property
    def _log_entries(self) -> dict[str, float]:
        """Skill -> log of its number of entries (each entry's start sums to 1)."""
        return {k: float(np.log(self.skills.count(k))) for k in self.skill_states}


@dataclass(frozen=True)
class EntryEmissions:
    """The log emissions of one arm's entry states at one observation, with the recognizer's
    rules (`learning/hmm/streaming.py`): the still penalty, the still cap and the time band.

    Attributes:
        bank: the arm's entry models.
        hold: (S,) the states of hold characters.
        motion: (S,) the states of motion characters.
        onset: (S,) the motion states that are an onset: a chain's first state and its copies
            (`HierarchicalModel.onset_rows`).
        hold_rows: the emission-table rows of the hold states.
    """

    bank: EntryBank
    hold: np.ndarray
    motion: np.ndarray
    onset: np.ndarray
    hold_rows: np.ndarray

    @classmethod
    def build(
        cls, bank: EntryBank, hold: np.ndarray, motion: np.ndarray, onset_rows: np.ndarray
    ) -> EntryEmissions:
        """From the hold and motion masks (S,) and the table rows of every onset."""
        return cls(
            bank=bank,
            hold=np.asarray(hold, dtype=bool),
            motion=np.asarray(motion, dtype=bool),
            onset=np.asarray(motion, dtype=bool) & np.isin(bank.rows, onset_rows),
            hold_rows=np.unique(bank.rows[np.asarray(hold, dtype=bool)]),
        )

    def __call__(
        self,
        table_log_b: np.ndarray,
        t_obs: int,
        *,
        still: bool | None,
        still_penalty: float,
        still_cap: bool = True,
        time_band: bool = True,
    ) -> np.ndarray:
        """(S,) log emissions of the entry states at observation t_obs (0-based), from the
        emission table's (rows,) for that observation.

        Args:
            still: whether the arm has held still (`StillTracker`); None: not known.
            still_penalty: nats per observation taken from a motion state while the arm holds
                still and from a hold state while it does not.
            still_cap: while still, an onset state scores at most what the best hold state does
                (before the penalty).
            time_band: states not yet reachable (`EntryBank.earliest_obs`) get -inf.
        """
        b = table_log_b[self.bank.rows]
        if still is not None and still_penalty:
            if still:
                if still_cap and self.hold_rows.size:
                    cap = float(np.max(table_log_b[self.hold_rows]))
                    b = np.where(self.onset, np.minimum(b, cap), b)
                b = b - still_penalty * self.motion
            else:
                b = b - still_penalty * self.hold
        if time_band:
            b = b + self.bank.time_mask(t_obs)
        return b


class _Chain:
    """Builder of one entry's states and transitions (local indices)."""

    def __init__(self) -> None:
        self.rows: list[int] = []
        self.symbols: list[str] = []
        self.trans: dict[tuple[int, int], float] = {}
        self.final: list[int] = []
        self.earliest: list[int] = []
        self.units: list[tuple[int, str]] = []  # (first state, symbol) of each unit, in order
        # (a unit's last state, its index, the probability of crossing, its own next unit's
        # first state): the exits that may cross to another entry (`_cross`)
        self.exits: list[tuple[int, int, float, int]] = []

    def state(self, symbol: str, row: int, earliest: int = 0) -> int:
        self.symbols.append(symbol)
        self.rows.append(row)
        self.earliest.append(earliest)
        return len(self.rows) - 1

    def add(self, i: int, j: int, p: float) -> None:
        if p > 0:
            self.trans[(i, j)] = self.trans.get((i, j), 0.0) + p


def _entry_chain(
    runs: list[Run],
    characters: dict[str, CharacterHMM],
    offsets: dict[str, int],
    filler_stay: float,
    earliest_fraction: float,
    *,
    cross_p: float,
) -> tuple[_Chain, int, int]:
    """One entry's chain; returns it with its opening filler and first unit's first state."""
    ch = _Chain()
    units: list[tuple[int, int, float]] = []  # (first state, last state, exit probability)
    for r in runs:
        earliest = int(earliest_fraction * r.start)
        if r.symbol == REST:
            s = ch.state(REST, offsets[REST], earliest)
            leave = 1.0 / max(r.length, 1)
            ch.add(s, s, 1.0 - leave)
            units.append((s, s, leave))
            ch.units.append((s, REST))
            continue
        c = characters[r.symbol]
        first = len(ch.rows)
        for k in range(c.n_states):
            ch.state(r.symbol, offsets[r.symbol] + k, earliest)
        for i in range(c.n_states - 1):
            for j in range(c.n_states):
                ch.add(first + i, first + j, float(c.transmat[i, j]))
        last = first + c.n_states - 1
        ch.add(last, last, 1.0 - c.exit_prob)
        units.append((first, last, c.exit_prob))
        ch.units.append((first, r.symbol))
    opening = ch.state(REST, offsets[REST])
    ch.add(opening, opening, filler_stay)
    ch.add(opening, units[0][0], 1.0 - filler_stay)
    for j, (_, last, leave) in enumerate(units):
        filler = ch.state(REST, offsets[REST], ch.earliest[last])  # reached from unit j
        ch.add(last, units[j][0], leave * REPEAT_P / 2)
        ch.add(last, units[max(j - 1, 0)][0], leave * REPEAT_P / 2)
        if j + 1 == len(units):  # the trailing filler: a finished recording may end here
            ch.add(last, filler, leave * (1.0 - REPEAT_P))
            ch.add(filler, filler, 1.0)
            ch.final += [last, filler]
            break
        nxt = units[j + 1][0]
        skip = units[j + 2][0] if j + 2 < len(units) else nxt
        ch.add(last, nxt, leave * (1.0 - FILLER_P - SKIP_P - REPEAT_P - cross_p))
        ch.exits.append((last, j, leave * cross_p, nxt))
        ch.add(last, skip, leave * SKIP_P)
        ch.add(last, filler, leave * FILLER_P)
        ch.add(filler, filler, filler_stay)
        ch.add(filler, nxt, 1.0 - filler_stay)
    return ch, opening, units[0][0]


def _cross(chains: list[tuple[str, int, _Chain]]) -> list[tuple[int, int, float]]:
    """The transitions (global from, global to, probability) of every exit of the chains
    (skill, first global state, chain): to the units of the skill's other entries that have
    the exit's own next primitive after the exit's primitive, the crossing probability
    shared among them; to its own next unit where there is none."""
    after: dict[tuple[str, str, str], list[tuple[int, int]]] = {}  # -> (chain, global state)
    for c, (skill, base, ch) in enumerate(chains):
        for (_, before), (first, symbol) in zip(ch.units, ch.units[1:]):
            after.setdefault((skill, before, symbol), []).append((c, base + first))
    out = []
    for c, (skill, base, ch) in enumerate(chains):
        for last, j, p, nxt in ch.exits:
            if p <= 0:
                continue
            key = (skill, ch.units[j][1], ch.units[j + 1][1])
            targets = [state for other, state in after.get(key, []) if other != c]
            if not targets:
                out.append((base + last, base + nxt, p))
                continue
            out += [(base + last, state, p / len(targets)) for state in targets]
    return out


def build_entry_bank(
    sequences: dict[str, list[Run]],
    skills: dict[str, str],
    characters: dict[str, CharacterHMM],
    table: EmissionTable,
    *,
    filler_length: float = FILLER_MEAN_OBS,
    earliest_fraction: float = EARLIEST_FRACTION,
    cross_p: float = CROSS_P,
) -> EntryBank:
    """The entry models of one arm.

    Args:
        sequences: demonstration -> its runs on this arm (symbols without a character are
            read as rest).
        skills: demonstration -> its skill.
        characters: the fitted characters.
        table: the model's emission table (rows of the rest model and every character).
        filler_length: mean length of a filler stretch, observations.
        earliest_fraction: a unit may be occupied from this fraction of its run's start on
            (0: from the first observation, no band).
        cross_p: probability that a unit's exit crosses to another entry of its skill
            (`CROSS_P`; 0: every entry on its own).

    Raises:
        HMMError: no demonstration has a run.
    """
    filler_stay = 1.0 - 1.0 / max(filler_length, 1.0)
    rows: list[int] = []
    symbols: list[str] = []
    earliest: list[int] = []
    r_idx: list[int] = []
    c_idx: list[int] = []
    vals: list[float] = []
    start: list[float] = []
    final: list[int] = []
    bounds = [0]
    demos: list[str] = []
    chains: list[tuple[str, int, _Chain]] = []
    for name, runs in sequences.items():
        known = [
            r if r.symbol == REST or r.symbol in characters else Run(REST, r.start, r.end)
            for r in runs
        ]
        merged: list[Run] = []
        for r in known:
            if merged and merged[-1].symbol == REST and r.symbol == REST:
                merged[-1] = Run(REST, merged[-1].start, r.end)
            else:
                merged.append(r)
        if not merged:
            continue
        ch, opening, first = _entry_chain(
            merged, characters, table.offsets, filler_stay, earliest_fraction, cross_p=cross_p
        )
        base = len(rows)
        chains.append((skills[name], base, ch))
        rows += ch.rows
        symbols += ch.symbols
        earliest += ch.earliest
        for (i, j), p in ch.trans.items():
            r_idx.append(base + i)
            c_idx.append(base + j)
            vals.append(p)
        s = np.zeros(len(ch.rows))
        s[opening], s[first] = FILLER_P, 1.0 - FILLER_P
        start += s.tolist()
        final += [base + f for f in ch.final]
        bounds.append(len(rows))
        demos.append(name)
    if not demos:
        raise HMMError("no demonstration has a run on this arm: no entry model")
    for i, j, p in _cross(chains):
        r_idx.append(i)
        c_idx.append(j)
        vals.append(p)
    n = len(rows)
    trans = sp.csr_matrix((vals, (r_idx, c_idx)), shape=(n, n))
    log_end = np.full(n, np.log(END_WHILE_MOVING))
    log_end[final] = 0.0
    with np.errstate(divide="ignore"):
        log_start = np.log(np.asarray(start))
    entry_skill = [skills[d] for d in demos]
    state_entry = np.repeat(np.arange(len(demos)), np.diff(bounds))
    skill_states = {
        k: np.flatnonzero(np.isin(state_entry, [e for e, s in enumerate(entry_skill) if s == k]))
        for k in dict.fromkeys(entry_skill)
    }
    return EntryBank(
        demos=tuple(demos),
        skills=tuple(entry_skill),
        symbols=np.asarray(symbols, dtype=object),
        rows=np.asarray(rows),
        bounds=np.asarray(bounds),
        log_start=log_start,
        trans=trans,
        log_end=log_end,
        earliest_obs=np.asarray(earliest, dtype=np.int64),
        skill_states=skill_states,
    )

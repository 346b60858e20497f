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

Unlike the first-order word models, an entry model remembers where in the sequence it is, so
two skills whose demonstrations start with the same primitives explain that start with the
same likelihood, until their sequences part (`docs/learning-recognition.md`: the first-order
models counted what follows a primitive over the whole of each skill, and took sides on
identical prefixes). A skill's likelihood is the mean over its entries of
P(o_left, o_right | entry), the arms independent given the entry.

All entries of one arm are stacked block-diagonally in one sparse transition matrix, so one
`ForwardFilter` advances them all.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from learning.hmm.composite import END_WHILE_MOVING, EmissionTable
from learning.hmm.exceptions import HMMError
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
    """

    demos: tuple[str, ...]
    skills: tuple[str, ...]
    symbols: np.ndarray
    rows: np.ndarray
    bounds: np.ndarray
    log_start: np.ndarray
    trans: sp.csr_matrix
    log_end: np.ndarray

    @property
    def n_states(self) -> int:
        return len(self.rows)

    def entry_log_likelihoods(self, log_alpha: np.ndarray, *, finished: bool = False) -> np.ndarray:
        """(E,) log P(o_1..o_t | entry) from the forward variables (S,) of the stacked model
        (with the end probabilities when `finished`)."""
        la = log_alpha + self.log_end if finished else log_alpha
        starts = self.bounds[:-1]
        top = np.maximum.reduceat(la, starts)
        shift = np.where(np.isfinite(top), top, 0.0)
        seg = np.repeat(np.arange(len(starts)), np.diff(self.bounds))
        with np.errstate(divide="ignore"):
            return shift + np.log(np.add.reduceat(np.exp(la - shift[seg]), starts))


class _Chain:
    """Builder of one entry's states and transitions (local indices)."""

    def __init__(self) -> None:
        self.rows: list[int] = []
        self.symbols: list[str] = []
        self.trans: dict[tuple[int, int], float] = {}
        self.final: list[int] = []

    def state(self, symbol: str, row: int) -> int:
        self.symbols.append(symbol)
        self.rows.append(row)
        return len(self.rows) - 1

    def add(self, i: int, j: int, p: float) -> None:
        if p > 0:
            self.trans[(i, j)] = self.trans.get((i, j), 0.0) + p


def _entry_chain(
    runs: list[Run],
    characters: dict[str, CharacterHMM],
    offsets: dict[str, int],
    filler_stay: float,
) -> tuple[_Chain, int, int]:
    """One entry's chain; returns it with its opening filler and first unit's first state."""
    ch = _Chain()
    units: list[tuple[int, int, float]] = []  # (first state, last state, exit probability)
    for r in runs:
        if r.symbol == REST:
            s = ch.state(REST, offsets[REST])
            leave = 1.0 / max(r.length, 1)
            ch.add(s, s, 1.0 - leave)
            units.append((s, s, leave))
            continue
        c = characters[r.symbol]
        first = len(ch.rows)
        for k in range(c.n_states):
            ch.state(r.symbol, offsets[r.symbol] + k)
        for i in range(c.n_states - 1):
            for j in range(c.n_states):
                ch.add(first + i, first + j, float(c.transmat[i, j]))
        last = first + c.n_states - 1
        ch.add(last, last, 1.0 - c.exit_prob)
        units.append((first, last, c.exit_prob))
    opening = ch.state(REST, offsets[REST])
    ch.add(opening, opening, filler_stay)
    ch.add(opening, units[0][0], 1.0 - filler_stay)
    for j, (_, last, leave) in enumerate(units):
        filler = ch.state(REST, offsets[REST])
        ch.add(last, units[j][0], leave * REPEAT_P / 2)
        ch.add(last, units[max(j - 1, 0)][0], leave * REPEAT_P / 2)
        if j + 1 == len(units):  # the trailing filler: a finished recording may end here
            ch.add(last, filler, leave * (1.0 - REPEAT_P))
            ch.add(filler, filler, 1.0)
            ch.final += [last, filler]
            break
        nxt = units[j + 1][0]
        skip = units[j + 2][0] if j + 2 < len(units) else nxt
        ch.add(last, nxt, leave * (1.0 - FILLER_P - SKIP_P - REPEAT_P))
        ch.add(last, skip, leave * SKIP_P)
        ch.add(last, filler, leave * FILLER_P)
        ch.add(filler, filler, filler_stay)
        ch.add(filler, nxt, 1.0 - filler_stay)
    return ch, opening, units[0][0]


def build_entry_bank(
    sequences: dict[str, list[Run]],
    skills: dict[str, str],
    characters: dict[str, CharacterHMM],
    table: EmissionTable,
    filler_length: float = FILLER_MEAN_OBS,
) -> EntryBank:
    """The entry models of one arm.

    Args:
        sequences: demonstration -> its runs on this arm (symbols without a character are
            read as rest).
        skills: demonstration -> its skill.
        characters: the fitted characters.
        table: the model's emission table (rows of the rest model and every character).
        filler_length: mean length of a filler stretch, observations.

    Raises:
        HMMError: no demonstration has a run.
    """
    filler_stay = 1.0 - 1.0 / max(filler_length, 1.0)
    rows: list[int] = []
    symbols: list[str] = []
    r_idx: list[int] = []
    c_idx: list[int] = []
    vals: list[float] = []
    start: list[float] = []
    final: list[int] = []
    bounds = [0]
    demos: list[str] = []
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
        ch, opening, first = _entry_chain(merged, characters, table.offsets, filler_stay)
        base = len(rows)
        rows += ch.rows
        symbols += ch.symbols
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
    n = len(rows)
    trans = sp.csr_matrix((vals, (r_idx, c_idx)), shape=(n, n))
    log_end = np.full(n, np.log(END_WHILE_MOVING))
    log_end[final] = 0.0
    with np.errstate(divide="ignore"):
        log_start = np.log(np.asarray(start))
    return EntryBank(
        demos=tuple(demos),
        skills=tuple(skills[d] for d in demos),
        symbols=np.asarray(symbols, dtype=object),
        rows=np.asarray(rows),
        bounds=np.asarray(bounds),
        log_start=log_start,
        trans=trans,
        log_end=log_end,
    )

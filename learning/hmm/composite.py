"""Character HMMs joined by a word model into one HMM over a whole arm stream, and Viterbi.

States: a rest state opening the sequence (context `START`), then for each primitive p of the
word model's vocabulary p's left-to-right chain and a rest state after p. Transitions:

- start: P(first run = REST) to the opening rest, P(first run = p) to p's first state;
- inside p: p's fitted transitions; p's last state leaves with p's `exit_prob`, split by the
  word model's `after[p]` between the first states of the next primitives and p's rest (its
  `END` share is the last state's end probability);
- a rest after c stays with 1 - 1 / (mean rest length of all skills) and leaves to the first
  states of the primitives with the word model's `after_rest[c]` (its `END` share is the end
  probability `log_end`, applied when a finished recording is scored; not a transition).

Emissions are rows of an `EmissionTable` shared by all composites of a model, so each
observation's Gaussian densities are computed once for every composite.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from learning.hmm.character import CharacterHMM, GaussianTerms, as_hmmlearn
from learning.hmm.exceptions import HMMError
from learning.hmm.words import END, REST, START, Run, WordModel

END_WHILE_MOVING = 1e-3  # end probability of a recording that stops before a primitive's last state


@dataclass(frozen=True)
class EmissionTable:
    """Gaussian states of the rest model and of every character, stacked.

    Attributes:
        means, variances: (G, F) standardized features.
        offsets: symbol (primitive name or `REST`) -> its first row.
    """

    means: np.ndarray
    variances: np.ndarray
    offsets: dict[str, int]

    @classmethod
    def build(cls, rest: CharacterHMM, characters: Mapping[str, CharacterHMM]) -> EmissionTable:
        models = [rest, *(characters[k] for k in sorted(characters))]
        offsets, row = {}, 0
        for name, m in zip([REST, *sorted(characters)], models, strict=True):
            offsets[name] = row
            row += m.n_states
        return cls(
            np.concatenate([m.means for m in models]),
            np.concatenate([m.variances for m in models]),
            offsets,
        )

    def log_densities(self, x: np.ndarray) -> np.ndarray:
        """(T, G) log densities of observations (T, F), or (G,) for one observation (F,)."""
        out = self._gaussian_terms.log_densities(x)
        return out[0] if np.ndim(x) == 1 else out

    @cached_property
    def _gaussian_terms(self) -> GaussianTerms:
        """The Gaussians' terms that do not depend on x, once per table (the
        streaming recognizer evaluates the table 50 times a second per arm)."""
        return GaussianTerms.of(self.means, self.variances)


@dataclass(frozen=True)
class CompositeHMM:
    """One arm's HMM over primitives and rests.

    Attributes:
        symbols: (S,) each state's primitive symbol or `REST`.
        rows: (S,) each state's row of the emission table.
        entry: (S,) True for the first state of a primitive or a rest (a new run starts there).
        log_start: (S,) log start probabilities.
        trans: (S, S) transition matrix (rows sum to 1).
        log_end: (S,) log probability that the sequence ends in each state.
    """

    symbols: np.ndarray
    rows: np.ndarray
    entry: np.ndarray
    log_start: np.ndarray
    trans: np.ndarray
    log_end: np.ndarray

    @property
    def n_states(self) -> int:
        return len(self.rows)

    def to_hmmlearn(self, table: EmissionTable):  # noqa: ANN201 (hmmlearn is untyped)
        """The same HMM as an hmmlearn `GaussianHMM` (checks of the forward recursion)."""
        return as_hmmlearn(
            np.exp(self.log_start), self.trans, table.means[self.rows], table.variances[self.rows]
        )


def build_composite(
    word: WordModel,
    characters: Mapping[str, CharacterHMM],
    rest: CharacterHMM,
    *,
    vocabulary: list[str] | None = None,
    rest_length: float | None = None,
) -> CompositeHMM:
    """Join the characters of `vocabulary` (default: the word model's, where fitted).

    `rest_length` (observations; default the word model's mean rest length) sets the rest
    states' self-loop; the model passes the pooled one, so that no skill pays more than another
    for stretches that only the rest state explains.

    Raises:
        HMMError: the rest model has more than one state, or no primitive is left.
    """
    if rest.n_states != 1:
        raise HMMError(f"the rest model must have one state, got {rest.n_states}")
    vocab = [p for p in (vocabulary or word.vocabulary) if p in characters]
    if not vocab:
        raise HMMError("no fitted character in the word model's vocabulary")
    symbols, rows, entry = [REST], [0], [True]
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    rest_of: dict[str, int] = {START: 0}
    offsets = EmissionTable.build(rest, characters).offsets  # rows of the model-wide table
    for p in vocab:
        c = characters[p]
        first[p] = len(rows)
        for k in range(c.n_states):
            symbols.append(p)
            rows.append(offsets[p] + k)
            entry.append(k == 0)
        last[p] = len(rows) - 1
        rest_of[p] = len(rows)
        symbols.append(REST)
        rows.append(0)
        entry.append(True)
    n = len(rows)
    trans = np.zeros((n, n))
    log_end = np.full(n, np.log(END_WHILE_MOVING))
    for p in vocab:
        c, i0 = characters[p], first[p]
        trans[i0 : i0 + c.n_states, i0 : i0 + c.n_states] = c.transmat
        trans[last[p], last[p]] = 1.0 - c.exit_prob
        nxt = word.probabilities(word.after[p], [*vocab, REST, END])
        log_end[last[p]] = np.log(nxt[END])
        go = 1.0 - nxt[END]
        for x, q in nxt.items():
            if x != END:
                trans[last[p], rest_of[p] if x == REST else first[x]] += c.exit_prob * q / go
    for ctx, i in rest_of.items():
        leave = 1.0 / max(word.mean_length(REST) if rest_length is None else rest_length, 1.0)
        nxt = word.probabilities(word.after_rest[ctx], [*vocab, END])
        log_end[i] = np.log(nxt[END])
        moving = 1.0 - nxt[END]
        trans[i, i] = 1.0 - leave
        for x in vocab:
            trans[i, first[x]] = leave * nxt[x] / moving
    start = np.zeros(n)
    p0 = word.probabilities(word.start, [*vocab, REST])
    start[0] = p0[REST]
    for x in vocab:
        start[first[x]] = p0[x]
    with np.errstate(divide="ignore"):
        return CompositeHMM(
            symbols=np.array(symbols),
            rows=np.array(rows),
            entry=np.array(entry),
            log_start=np.log(start),
            trans=trans,
            log_end=log_end,
        )


def viterbi(model: CompositeHMM, log_b: np.ndarray, *, finished: bool = True) -> np.ndarray:
    """(T,) most probable state path for emission log densities log_b (T, S).

    Args:
        model: the composite.
        log_b: (T, S) log densities of its states.
        finished: the recording is complete (the end probabilities weigh the last state).
    """
    t_len = len(log_b)
    if t_len == 0:
        return np.zeros(0, dtype=int)
    with np.errstate(divide="ignore"):
        log_a = np.log(model.trans)
    delta = model.log_start + log_b[0]
    back = np.zeros((t_len, model.n_states), dtype=np.int32)
    for t in range(1, t_len):
        scores = delta[:, None] + log_a
        back[t] = np.argmax(scores, axis=0)
        delta = scores[back[t], np.arange(model.n_states)] + log_b[t]
    if finished:
        delta = delta + model.log_end
    path = np.zeros(t_len, dtype=int)
    path[-1] = int(np.argmax(delta))
    for t in range(t_len - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    return path


def runs_of(model: CompositeHMM, path: np.ndarray) -> list[Run]:
    """The runs a state path implies: a new run where the path enters a first state from
    another state (so a primitive repeated back to back gives two runs)."""
    runs: list[Run] = []
    start = 0
    for t in range(1, len(path) + 1):
        if t == len(path) or (model.entry[path[t]] and path[t] != path[t - 1]):
            sym = str(model.symbols[path[start]])
            if runs and runs[-1].symbol == REST and sym == REST:
                runs[-1] = Run(REST, runs[-1].start, t)
            else:
                runs.append(Run(sym, start, t))
            start = t
    return runs

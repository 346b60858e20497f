"""Word models: how a skill strings primitives together, per arm.

One arm of one demonstration is a sequence of runs: a primitive (its symbol) or `REST` (the arm
still between primitives). A word model counts, over the demonstrations of one skill:

- `start[x]`: the first run, x a primitive or `REST`;
- `after[p][x]`: what follows primitive p, x a primitive (directly), `REST` or `END` (the
  recording ends in p: the library keeps holds as primitives, so most sequences end so);
- `after_rest[p][x]`: what follows the rest after p (p = `START` for a rest that opens the arm's
  sequence), x a primitive or `END`;
- durations: each primitive's and each rest's lengths in observations (log-normal).

Probabilities back off to the skill's own symbol frequencies (interpolated Dirichlet smoothing):
P(x | ctx) = (c(ctx, x) + BETA u(x)) / (c(ctx) + BETA), u(x) = (n(x) + GAMMA / |targets|) /
(N + GAMMA), n(x) the runs of x in the skill (of `END`: its sequences). An unseen transition stays
possible (a new or badly decoded sequence needs it), and it is cheaper towards a primitive the
skill uses than towards one it never used; plain add-k smoothing would make a skill that never
used p the best explanation of anything after p. Updating after a demonstration is adding its
counts.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

REST = "-"  # an arm at rest between primitives
START = "^"  # context of a rest before the first primitive
END = "$"
BETA = 1.0  # weight of the skill's symbol frequencies in a context's transitions
GAMMA = 1.0  # weight of the uniform distribution in the symbol frequencies
LOG_DURATION_FLOOR = 0.25  # std of log duration for a symbol seen once or always alike


@dataclass(frozen=True)
class Run:
    """One run of an arm: symbol (a primitive's, or `REST`), observations [start, end)."""

    symbol: str
    start: int
    end: int

    @property
    def length(self) -> int:
        return self.end - self.start


@dataclass
class WordModel:
    """Transition and duration counts of one skill on one arm (module docstring)."""

    start: Counter[str] = field(default_factory=Counter)
    after: defaultdict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))
    after_rest: defaultdict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))
    durations: defaultdict[str, list[int]] = field(default_factory=lambda: defaultdict(list))
    sequences: int = 0

    @property
    def vocabulary(self) -> list[str]:
        """The primitives this arm used in this skill, sorted."""
        return sorted(k for k in self.durations if k != REST)

    def add(self, runs: Sequence[Run]) -> None:
        """Count one arm sequence (consecutive runs; REST runs between primitives)."""
        self.sequences += 1
        prev: str = START
        after_rest = True  # a sequence opens as if after a rest (context START)
        for k, r in enumerate(runs):
            self.durations[r.symbol].append(r.length)
            if k == 0:
                self.start[r.symbol] += 1
            if r.symbol == REST:
                if not after_rest:
                    self.after[prev][REST] += 1
                after_rest = True
                continue
            if after_rest:
                self.after_rest[prev][r.symbol] += 1
            else:
                self.after[prev][r.symbol] += 1
            prev, after_rest = r.symbol, False
        if after_rest:
            self.after_rest[prev][END] += 1
        else:
            self.after[prev][END] += 1

    def probabilities(self, counts: Counter[str], targets: Iterable[str]) -> dict[str, float]:
        """Smoothed distribution of `counts` over `targets`."""
        t = list(targets)
        n = {x: self.sequences if x == END else len(self.durations.get(x, ())) for x in t}
        total_n = sum(n.values())
        uni = {x: (n[x] + GAMMA / len(t)) / (total_n + GAMMA) for x in t}
        total = sum(counts[x] for x in t) + BETA
        return {x: (counts[x] + BETA * uni[x]) / total for x in t}

    def duration(self, symbol: str) -> tuple[float, float]:
        """(mean, std) of log duration in observations (std floored)."""
        d = np.log(np.maximum(np.asarray(self.durations.get(symbol, [1]), dtype=float), 1.0))
        return float(d.mean()), max(float(d.std()), LOG_DURATION_FLOOR)

    def mean_length(self, symbol: str) -> float:
        """Mean length in observations (1 if never seen)."""
        d = self.durations.get(symbol)
        return float(np.mean(d)) if d else 1.0

    def log_score(self, runs: Sequence[Run], *, complete: bool = True) -> float:
        """log P(run sequence | this word model): transitions and log-normal durations.

        Args:
            runs: the arm's runs.
            complete: the sequence ended (adds the end probability).
        """
        vocab = self.vocabulary
        prims = [r.symbol for r in runs if r.symbol != REST]
        vocab = sorted(set(vocab) | set(prims))
        out = 0.0
        prev, after_rest = START, True
        for r in runs:
            mu, sd = self.duration(r.symbol)
            z = (np.log(max(r.length, 1)) - mu) / sd
            out += -0.5 * z * z - np.log(sd * np.sqrt(2 * np.pi))
            if r.symbol == REST:
                if not after_rest:
                    out += np.log(self.probabilities(self.after[prev], [*vocab, REST, END])[REST])
                after_rest = True
                continue
            if after_rest:
                p = self.probabilities(self.after_rest[prev], [*vocab, END])[r.symbol]
            else:
                p = self.probabilities(self.after[prev], [*vocab, REST, END])[r.symbol]
            out += np.log(p)
            prev, after_rest = r.symbol, False
        if complete and after_rest:
            out += np.log(self.probabilities(self.after_rest[prev], [*vocab, END])[END])
        elif complete:
            out += np.log(self.probabilities(self.after[prev], [*vocab, REST, END])[END])
        return float(out)


def merge(models: Iterable[WordModel]) -> WordModel:
    """The word model of several pooled (the primitive transition model of all skills)."""
    out = WordModel()
    for m in models:
        out.start.update(m.start)
        for k, c in m.after.items():
            out.after[k].update(c)
        for k, c in m.after_rest.items():
            out.after_rest[k].update(c)
        for k, d in m.durations.items():
            out.durations[k].extend(d)
        out.sequences += m.sequences
    return out

"""The dictionary of manipulation sequences: a prefix tree over primitive symbols.

A demonstration's sequence is its primitives on both arms in order of their start, each symbol
tagged with its arm ("left:p3"). Every node counts the demonstrations of each skill whose
sequence passes through it; a node where sequences end holds entries (skill -> count), each
entry's skill having its word model (`learning/hmm/words.py`) beside it in the model.

`query(prefix)` walks the tree as far as the prefix goes: the skills still possible are the
ones counted at the deepest node reached, with probabilities proportional to their counts, and
the match is unambiguous when one skill is left. `insert` says whether the sequence made a new
skill, a new entry of a known skill (a sequence that matched nothing is accepted as new), or
repeated an entry.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass
class TrieNode:
    """Children by symbol; skills counted through the node and ending at it."""

    children: dict[str, TrieNode] = field(default_factory=dict)
    through: Counter[str] = field(default_factory=Counter)
    ends: Counter[str] = field(default_factory=Counter)


@dataclass(frozen=True)
class DictionaryQuery:
    """Answer to a prefix query.

    Attributes:
        matched: symbols of the prefix found in the tree (all of them if `complete`).
        complete: the whole prefix is in the tree.
        skills: skill -> probability, best first, for the skills still possible.
        unambiguous: exactly one skill is possible.
    """

    matched: int
    complete: bool
    skills: dict[str, float]
    unambiguous: bool


@dataclass
class Dictionary:
    """Prefix tree of the demonstrations' sequences."""

    root: TrieNode = field(default_factory=TrieNode)

    @property
    def skills(self) -> list[str]:
        """The skills with at least one entry, sorted."""
        return sorted(self.root.through)

    def insert(self, symbols: Sequence[str], skill: str) -> str:
        """Add one sequence; returns "new_skill", "new_entry" or "known"."""
        kind = "new_skill" if skill not in self.root.through else "known"
        node = self.root
        node.through[skill] += 1
        for s in symbols:
            node = node.children.setdefault(s, TrieNode())
            node.through[skill] += 1
        if kind == "known" and node.ends[skill] == 0:
            kind = "new_entry"
        node.ends[skill] += 1
        return kind

    def query(self, prefix: Sequence[str]) -> DictionaryQuery:
        """Skills still possible after `prefix` (module docstring)."""
        node, matched = self.root, 0
        for s in prefix:
            if s not in node.children:
                break
            node = node.children[s]
            matched += 1
        total = sum(node.through.values())
        skills = {k: v / total for k, v in node.through.most_common()} if total else {}
        return DictionaryQuery(matched, matched == len(prefix), skills, len(skills) == 1)

    def entries(self) -> list[tuple[tuple[str, ...], str, int]]:
        """(sequence, skill, count) of every entry, depth first."""
        out: list[tuple[tuple[str, ...], str, int]] = []

        def walk(node: TrieNode, path: tuple[str, ...]) -> None:
            for k, c in sorted(node.ends.items()):
                out.append((path, k, c))
            for s in sorted(node.children):
                walk(node.children[s], (*path, s))

        walk(self.root, ())
        return out


TAU = 1.0  # edit cost per e-fold of probability in `PrefixMatcher.query`
MIN_WEIGHT = 0.05  # edit cost of a symbol every skill uses alike (`symbol_weights`)


@dataclass(frozen=True)
class Entry:
    """One demonstration's sequences per arm (primitive symbols), under its skill."""

    skill: str
    arms: dict[str, tuple[str, ...]]


def symbol_weights(entries: Sequence[Entry], *, floor: float = MIN_WEIGHT) -> dict[str, float]:
    """Edit cost of each symbol: 1 - H(skill | symbol) / log(skills), floored at `floor`.

    A symbol's skill distribution counts its occurrences per skill divided by that skill's
    entries; a hold that every skill uses costs almost nothing to insert, delete or confuse,
    a primitive only one skill uses costs 1.
    """
    skills = sorted({e.skill for e in entries})
    if len(skills) < 2:
        return {}
    per_skill = Counter(e.skill for e in entries)
    counts: dict[str, Counter[str]] = {}
    for e in entries:
        for seq in e.arms.values():
            for sym in seq:
                counts.setdefault(sym, Counter())[e.skill] += 1
    out = {}
    for sym, c in counts.items():
        p = np.array([c[k] / per_skill[k] for k in skills])
        p = p[p > 0] / p.sum()
        h = float(-(p * np.log(p)).sum())
        out[sym] = max(1.0 - h / np.log(len(skills)), floor)
    return out


class PrefixMatcher:
    """Approximate dictionary lookup of the primitives recognized so far, token by token.

    Exact prefix walks break on the first misrecognized primitive, so the skills are ranked by
    a weighted edit distance between the recognized sequence of each arm and the best-matching
    prefix of each entry's (the whole entry once the recording is finished), summed over the
    arms of the same entry: d_k = min over the entries of skill k; P(k) proportional to
    exp(-d_k / TAU). Inserting or deleting symbol s costs its weight w(s), substituting a for b
    max(w(a), w(b)); symbols without a weight weigh 1, and by default none has one (plain edit
    distance). `symbol_weights` makes the symbols every skill uses cheap; on the held-out
    scripted demonstrations it ranked worse (docs/learning-recognition.md): a handover and a
    handover_back differ in how many of the shared primitives they chain, not in which.
    One dynamic-programming row per entry and arm is kept and advanced by one token in
    O(entry length): nothing is rescored.
    """

    def __init__(self, entries: Sequence[Entry], weights: dict[str, float] | None = None) -> None:
        self.entries = list(entries)
        self.weights = {} if weights is None else weights
        self._w = [
            {a: np.array([self.weights.get(x, 1.0) for x in s]) for a, s in e.arms.items()}
            for e in self.entries
        ]
        self._cum = [
            {a: np.concatenate([[0.0], np.cumsum(w)]) for a, w in ws.items()} for ws in self._w
        ]
        self.rows = [{a: c.copy() for a, c in cum.items()} for cum in self._cum]
        self.tokens: dict[str, list[str]] = {}
        # distances(complete) since the last push: the streaming recognizer reads them at every
        # observation, and they change only with a token
        self._distances: dict[bool, dict[str, float]] = {}

    def push(self, arm: str, symbol: str) -> None:
        """One more recognized primitive on `arm`."""
        self.tokens.setdefault(arm, []).append(symbol)
        self._distances.clear()
        wa = self.weights.get(symbol, 1.0)
        for e, rows, ws, cums in zip(self.entries, self.rows, self._w, self._cum, strict=True):
            if arm not in e.arms:
                rows[arm] = rows.get(arm, np.zeros(1)) + wa
                continue
            seq, w, cum, old = e.arms[arm], ws[arm], cums[arm], rows[arm]
            # new[j] = min(old[j] + w(a), old[j-1] + mismatch, new[j-1] + w(e_j)); the last
            # term chains along the row: new[j] - cum[j] = running min of (x_i - cum[i])
            same = np.array([x == symbol for x in seq], dtype=bool)
            match = old[:-1] + np.where(same, 0.0, np.maximum(w, wa))
            x = np.concatenate([[old[0] + wa], np.minimum(match, old[1:] + wa)])
            rows[arm] = np.minimum.accumulate(x - cum) + cum

    def distances(self, *, complete: bool = False) -> dict[str, float]:
        """Skill -> edit distance of the best entry (prefix match unless `complete`)."""
        cached = self._distances.get(complete)
        if cached is not None:
            return dict(cached)
        out: dict[str, float] = {}
        for e, rows in zip(self.entries, self.rows, strict=True):
            d = float(sum(r[-1] if complete else r.min() for r in rows.values()))
            out[e.skill] = min(out.get(e.skill, np.inf), d)
        self._distances[complete] = out
        return dict(out)

    def query(self, *, complete: bool = False) -> dict[str, float]:
        """Skill -> probability, best first."""
        d = self.distances(complete=complete)
        if not d:
            return {}
        names = sorted(d)
        v = -np.array([d[k] for k in names]) / TAU
        p = np.exp(v - v.max())
        p /= p.sum()
        order = np.argsort(-p, kind="stable")
        return {names[i]: float(p[i]) for i in order}

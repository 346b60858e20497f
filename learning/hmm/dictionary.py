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


TAU = 1.0  # edit operations per e-fold of probability in `PrefixMatcher.query`


@dataclass(frozen=True)
class Entry:
    """One demonstration's sequences per arm (primitive symbols), under its skill."""

    skill: str
    arms: dict[str, tuple[str, ...]]


class PrefixMatcher:
    """Approximate dictionary lookup of the primitives recognized so far, token by token.

    Exact prefix walks break on the first misrecognized primitive, so the skills are ranked by
    edit distance (insertions, deletions and substitutions cost 1) between the recognized
    sequence of each arm and the best-matching prefix of each entry's (the whole entry once the
    recording is finished), summed over the arms of the same entry: d_k = min over the entries
    of skill k. P(k) is proportional to exp(-d_k / TAU). One dynamic-programming row per entry
    and arm is kept and advanced by one token in O(entry length), so nothing is rescored.
    """

    def __init__(self, entries: Sequence[Entry]) -> None:
        self.entries = list(entries)
        self.rows = [
            {a: np.arange(len(s) + 1, dtype=np.int64) for a, s in e.arms.items()}
            for e in self.entries
        ]
        self.tokens: dict[str, list[str]] = {}

    def push(self, arm: str, symbol: str) -> None:
        """One more recognized primitive on `arm`."""
        self.tokens.setdefault(arm, []).append(symbol)
        for e, rows in zip(self.entries, self.rows, strict=True):
            seq = e.arms.get(arm, ())
            old = rows.setdefault(arm, np.arange(len(seq) + 1, dtype=np.int64))
            # new[j] = min(old[j] + 1, old[j-1] + mismatch, new[j-1] + 1); the last term (an
            # entry symbol skipped) chains along the row: new[j] - j = running min of (x_i - i)
            match = old[:-1] + np.array([s != symbol for s in seq], dtype=np.int64)
            x = np.concatenate([[old[0] + 1], np.minimum(match, old[1:] + 1)])
            j = np.arange(len(x))
            rows[arm] = np.minimum.accumulate(x - j) + j

    def distances(self, *, complete: bool = False) -> dict[str, float]:
        """Skill -> edit distance of the best entry (prefix match unless `complete`)."""
        out: dict[str, float] = {}
        for e, rows in zip(self.entries, self.rows, strict=True):
            d = float(sum(int(r[-1] if complete else r.min()) for r in rows.values()))
            out[e.skill] = min(out.get(e.skill, np.inf), d)
        return out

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

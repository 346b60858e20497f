"""The hierarchical model: characters, word models and the dictionary, updated per demonstration.

`HierarchicalModel.observe(demo, library)` runs after `library.learn(demo)` (`learn` does both):

1. the demonstration's observations (`learning/hmm/features.py`) and its segments (the
   sources of the library's instances from it) are kept, so later refits need no recording;
2. each primitive's instances (`Primitive.instances`, found by `Segment.source`) give the
   observation slices its character HMM is fitted on; a character is refitted only when its
   instance set changed (a new instance, a fuse, a split), dropped when its primitive was pruned;
3. the rest model (one Gaussian state) is refitted on the observations outside every segment;
4. every demonstration's arm sequences are relabelled with the current primitives (a segment no
   primitive holds counts as rest) and the word models of the skills are recounted;
5. the dictionary is rebuilt from those sequences; the new demonstration's insertion says
   whether it brought a new skill, a new entry (a sequence matching nothing is accepted), or a
   known one;
6. the hold primitives (still segments, which the library matches by gripper state alone) are
   noted with their gripper states (`holds`), for the decoder's hold rule
   (`learning/hmm/recognize.py`).

Each step's changes are returned as `ModelChange`s and appended to `log`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from learning.hmm.character import CharacterHMM, fit_character
from learning.hmm.composite import CompositeHMM, EmissionTable, build_composite
from learning.hmm.dictionary import Dictionary, Entry
from learning.hmm.entries import EntryBank, build_entry_bank
from learning.hmm.exceptions import HMMError
from learning.hmm.features import Observations, arm_observations
from learning.hmm.words import REST, Run, WordModel, merge

if TYPE_CHECKING:
    from learning.library import Demonstration, Library

MIN_REST_OBS = 4  # observations of rest needed to fit the rest model


def symbol(pid: int) -> str:
    """The dictionary symbol of primitive `pid`."""
    return f"p{pid}"


@dataclass(frozen=True)
class DemoRecord:
    """What the model keeps of one demonstration: its observations per arm and its segments
    (arm, t0 s, t1 s) as the library cut them."""

    name: str
    skill: str
    obs: dict[str, Observations]
    segments: tuple[tuple[str, float, float], ...]


def _learned_segments(
    library: Library, demo: Demonstration
) -> tuple[tuple[str, float, float], ...]:
    """(arm, t0 s, t1 s) of the segments the library took from `demo`: its instances' sources
    (`Library.learn` may join pieces into one run, so these are not always `Library.segments`),
    or the library's pieces if none of them is left."""
    learned = sorted(
        {
            (s.source[1], s.source[2], s.source[3])
            for p in library.primitives.values()
            for s in p.instances
            if s.source[0] == demo.name
        }
    )
    if learned:
        return tuple(learned)
    return tuple((s.source[1], s.source[2], s.source[3]) for s in library.segments(demo))


@dataclass(frozen=True)
class ModelChange:
    """One logged change: kind ("fit", "refit", "drop", "new_skill", "new_entry", "known")."""

    kind: str
    subject: str
    demo: str
    reason: str


@dataclass
class HierarchicalModel:
    """Characters (one per primitive), rest, word models (skill -> arm -> model), dictionary."""

    demos: dict[str, DemoRecord] = field(default_factory=dict)
    characters: dict[str, CharacterHMM] = field(default_factory=dict)
    rest: CharacterHMM | None = None
    words: dict[str, dict[str, WordModel]] = field(default_factory=dict)
    dictionary: Dictionary = field(default_factory=Dictionary)
    fitted_on: dict[str, tuple[tuple[str, str, float, float], ...]] = field(default_factory=dict)
    sequences: dict[str, dict[str, list[Run]]] = field(default_factory=dict)
    log: list[ModelChange] = field(default_factory=list)
    holds: dict[str, tuple[bool, bool, bool]] = field(default_factory=dict)
    _cache: dict[str, object] = field(default_factory=dict, repr=False)

    @property
    def skills(self) -> list[str]:
        return sorted(self.words)

    @property
    def arms(self) -> list[str]:
        return sorted({a for w in self.words.values() for a in w})

    def learn(self, demo: Demonstration, library: Library) -> list[ModelChange]:
        """`library.learn(demo)` then `observe(demo, library)`."""
        library.learn(demo)
        return self.observe(demo, library)

    def observe(self, demo: Demonstration, library: Library) -> list[ModelChange]:
        """Update every level after the library learned `demo` (module docstring)."""
        obs = {
            arm: arm_observations(demo.t, a.pos, a.quat, a.force, a.grip)
            for arm, a in demo.arms.items()
        }
        segs = _learned_segments(library, demo)
        self.demos[demo.name] = DemoRecord(demo.name, demo.skill, obs, segs)
        changes = self._fit_characters(library, demo.name)
        self._fit_rest()
        changes += self._count_words(library, demo.name)
        self.holds = {
            symbol(p.id): (*p.instances[0].grip, p.instances[0].loaded)
            for p in library.primitives.values()
            if p.instances and p.instances[0].still and symbol(p.id) in self.characters
        }
        self._cache.clear()
        self.log += changes
        return changes

    def _labels(self, library: Library) -> dict[tuple[str, str, float, float], str]:
        """(demo, arm, t0, t1) -> primitive symbol, for every instance of the library."""
        return {s.source: symbol(p.id) for p in library.primitives.values() for s in p.instances}

    def _slice(self, demo: str, arm: str, t0: float, t1: float) -> np.ndarray:
        o = self.demos[demo].obs[arm]
        i0, i1 = np.searchsorted(o.t, t0), np.searchsorted(o.t, t1, side="right")
        return o.x[i0:i1]

    def _fit_characters(self, library: Library, demo: str) -> list[ModelChange]:
        changes = []
        alive = set()
        for p in library.primitives.values():
            name = symbol(p.id)
            sources = tuple(sorted(s.source for s in p.instances if s.source[0] in self.demos))
            seqs = [self._slice(*src) for src in sources]
            usable = [x for x in seqs if len(x) >= 2]
            if not usable:
                continue
            alive.add(name)
            if self.fitted_on.get(name) == sources:
                continue
            kind = "refit" if name in self.characters else "fit"
            self.characters[name] = fit_character(name, usable)
            self.fitted_on[name] = sources
            c = self.characters[name]
            changes.append(
                ModelChange(
                    kind,
                    name,
                    demo,
                    f"{len(usable)} instances, {c.n_obs} observations: {c.n_states} states by BIC",
                )
            )
        for name in sorted(set(self.characters) - alive):
            del self.characters[name]
            del self.fitted_on[name]
            changes.append(ModelChange("drop", name, demo, "primitive left the library"))
        return changes

    def _fit_rest(self) -> None:
        """One Gaussian state on the observations outside every segment; when the segments
        tile the recordings (the library keeps holds as primitives), on all observations, a
        broad background state that only the transition model's pseudo counts reach."""
        parts, every = [], []
        for rec in self.demos.values():
            for arm, o in rec.obs.items():
                moving = np.zeros(len(o.t), dtype=bool)
                for a, t0, t1 in rec.segments:
                    if a == arm:
                        moving |= (o.t >= t0) & (o.t <= t1)
                parts.append(o.x[~moving])
                every.append(o.x)
        x = np.concatenate(parts)
        if len(x) < MIN_REST_OBS:
            x = np.concatenate(every)
        if len(x) < MIN_REST_OBS:
            raise HMMError(f"rest model: {len(x)} observations, need >= {MIN_REST_OBS}")
        from learning.hmm.character import MIN_VAR

        self.rest = CharacterHMM(
            name=REST,
            startprob=np.ones(1),
            transmat=np.ones((1, 1)),
            means=x.mean(axis=0, keepdims=True),
            variances=x.var(axis=0, keepdims=True) + MIN_VAR,
            exit_prob=1.0,
            bic=0.0,
            n_obs=len(x),
        )

    def runs(
        self, rec: DemoRecord, labels: dict[tuple[str, str, float, float], str]
    ) -> dict[str, list[Run]]:
        """Arm -> runs of a kept demonstration under the current primitives."""
        out = {}
        for arm, o in rec.obs.items():
            lab = np.full(len(o.t), REST, dtype=object)
            for a, t0, t1 in rec.segments:
                name = labels.get((rec.name, a, t0, t1))
                if a == arm and name in self.characters:
                    lab[(o.t >= t0) & (o.t <= t1)] = name
            runs: list[Run] = []
            start = 0
            for t in range(1, len(lab) + 1):
                if t == len(lab) or lab[t] != lab[t - 1]:
                    runs.append(Run(str(lab[start]), start, t))
                    start = t
            out[arm] = runs
        return out

    def _count_words(self, library: Library, demo: str) -> list[ModelChange]:
        labels = self._labels(library)
        self.sequences = {name: self.runs(rec, labels) for name, rec in self.demos.items()}
        kind = self.rebuild_words()[demo]
        skill = self.demos[demo].skill
        return [ModelChange(kind, skill, demo, f"sequence inserted as {kind}")]

    def rebuild_words(self) -> dict[str, str]:
        """Recount the word models and rebuild the dictionary from `sequences`, in the order
        the demonstrations were learned; returns each demonstration's insertion kind."""
        self.words = {}
        self.dictionary = Dictionary()
        kinds = {}
        for name, runs in self.sequences.items():
            rec = self.demos[name]
            for arm, r in runs.items():
                self.words.setdefault(rec.skill, {}).setdefault(arm, WordModel()).add(r)
            kinds[name] = self.dictionary.insert(tokens(runs, rec.obs), rec.skill)
        self._cache.clear()
        return kinds

    def state_kinds(self, symbols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(S,) bool each, for the states of a composite or entry bank (their `symbols`): the
        hold characters' states and the motion characters' (rest is neither). Without holds
        (an older model file) both are all False: nothing is told apart."""
        if not self.holds:
            return np.zeros(len(symbols), bool), np.zeros(len(symbols), bool)
        hold = np.isin(symbols, list(self.holds))
        return hold, ~hold & (symbols != REST)

    def onset_rows(self) -> np.ndarray:
        """The emission-table rows of every motion's onset: the first state of a motion
        character of two or more states with its copies (`character.py`'s negative-binomial
        first state: the leading states whose emission is state 0's)."""
        out: list[int] = []
        offsets = self.table.offsets
        for name, c in self.characters.items():
            if name in self.holds or c.n_states < 2:
                continue
            same = np.all(c.means == c.means[0], axis=1) & np.all(
                c.variances == c.variances[0], axis=1
            )
            copies = c.n_states - 1 if same.all() else int(np.argmin(same))
            out += [offsets[name] + k for k in range(copies)]
        return np.asarray(out, dtype=np.int64)

    def hold_symbols(self) -> dict[tuple[bool, bool, bool], str]:
        """Gripper states (closed at start, at end) and load -> the hold primitive for them: of the
        holds with these states, the one with most runs in the kept demonstrations."""
        used = {s: 0 for s in self.holds}
        for runs in self.sequences.values():
            for rs in runs.values():
                for r in rs:
                    if r.symbol in used:
                        used[r.symbol] += 1
        out: dict[tuple[bool, bool, bool], str] = {}
        for s in sorted(self.holds, key=lambda s: (-used[s], s)):
            out.setdefault(self.holds[s], s)
        return out

    def entries(self) -> list[Entry]:
        """The dictionary's entries: every demonstration's primitive sequence per arm."""
        return [
            Entry(
                self.demos[name].skill,
                {a: tuple(r.symbol for r in rs if r.symbol != REST) for a, rs in runs.items()},
            )
            for name, runs in self.sequences.items()
        ]

    # Composite models, built on demand and cached until the next update.

    @property
    def table(self) -> EmissionTable:
        """The emission table of the rest model and every character."""
        if self.rest is None:
            raise HMMError("the model has learned no demonstration")
        key = "table"
        if key not in self._cache:
            self._cache[key] = EmissionTable.build(self.rest, self.characters)
        return self._cache[key]  # type: ignore[return-value]

    def entry_bank(self, arm: str) -> EntryBank:
        """The entry models of every kept demonstration on one arm (`learning/hmm/entries.py`)."""
        key = f"entries/{arm}"
        if key not in self._cache:
            self._cache[key] = build_entry_bank(
                {n: runs[arm] for n, runs in self.sequences.items() if arm in runs},
                {n: rec.skill for n, rec in self.demos.items()},
                self.characters,
                self.table,
            )
        return self._cache[key]  # type: ignore[return-value]

    def composite(self, skill: str | None, arm: str) -> CompositeHMM:
        """The composite of one skill on one arm; `skill=None`: all skills pooled."""
        key = f"{skill}/{arm}"
        if key not in self._cache:
            if self.rest is None:
                raise HMMError("the model has learned no demonstration")
            pooled = merge(w[arm] for w in self.words.values() if arm in w)
            if skill is None:
                word = pooled
            elif skill in self.words and arm in self.words[skill]:
                word = self.words[skill][arm]
            else:
                raise HMMError(f"no word model for skill {skill!r} on arm {arm!r}")
            # Every skill joins every character: the skills differ in how they string them
            # (transitions, ends), so a primitive a skill never used costs a pseudo count, not
            # an unexplainable stretch.
            vocab = sorted(self.characters)
            self._cache[key] = build_composite(
                word,
                self.characters,
                self.rest,
                vocabulary=vocab,
                rest_length=pooled.mean_length(REST),
            )
        return self._cache[key]  # type: ignore[return-value]


def tokens(runs: dict[str, list[Run]], obs: dict[str, Observations]) -> list[str]:
    """The dictionary sequence: primitive runs of all arms ordered by start time, arm-tagged."""
    items = [
        (float(obs[arm].t[r.start]), arm, r.symbol)
        for arm, rs in runs.items()
        for r in rs
        if r.symbol != REST
    ]
    return [f"{arm}:{s}" for _, arm, s in sorted(items)]

"""Takes: a checked stretch of scripted phases performed again when its check fails.

A surgeon who sees a throw go wrong does it again; the scripted operator does the same with
the simulator's own fork. Before a stretch of phases that its task checks starts, the whole
session is snapshotted (MuJoCo's integration state, the controllers, the teleoperation, the
devices and the script: `TeleopSession.snapshot`, `ScriptedOperator.snapshot`). When the
stretch's last phase ends, the check reads the scene (say: is the thread wound 1.5 turns round
the jaws). A fail restores the snapshot and performs the stretch again as the next take, its
phases' durations and via points drawn again from streams of their own (`ScriptedOperator`,
`motions.jitter`). A stretch that fails `MAX_TAKES` times sends the operator back to the
stretch before it, whose outcome may be the cause (where the loops lie after the winding
decides the strip), and so on; `MAX_RETAKES` in all, after which the take that failed stands
and later checks are not made.

The rows of the session are held back from the first checked stretch until the last has
passed (a fall-back must be able to undo stretches that passed), then written in order. So
the recording holds one continuous take of every phase, replayable bit for bit from its first
snapshot, and its labels say how often each checked stretch was performed (`Take`). A first
take runs exactly as it would without checks: a demonstration whose checks all pass at once
is the same, bit for bit. A crash while rows are held back loses them, never the rows before.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from workcell.session import RowSink, SessionSnapshot, TeleopSession
from workcell.tasks.operator import ScriptedOperator, TaskContext

MAX_TAKES = 6  # takes of a checked stretch of phases at most, within one take of the one before
MAX_RETAKES = 5  # retakes in one demonstration at most


@dataclass(frozen=True)
class PhaseCheck:
    """A check the operator makes when phase `last` ends (`passes` reads the scene); a failed
    one is performed again from the start of phase `first` (the same phase, or an earlier one
    whose outcome decides it: where the thread hangs when the winding starts)."""

    first: str
    last: str
    passes: Callable[[TaskContext], bool]
    takes: int | None = None  # takes of this stretch at most (None: the rehearsal's max_takes);
    #   1 sends a failure straight back to the stretch before


@dataclass(frozen=True)
class Take:
    """How a checked stretch went: its phases, the place of its first in the task (0-based),
    and the takes it needed (1 when the first passed); `passed` False when even the last
    failed."""

    first: str
    last: str
    index: int
    takes: int
    passed: bool

    def to_dict(self) -> dict[str, str | int | bool]:
        return {
            "first": self.first,
            "last": self.last,
            "index": self.index,
            "takes": self.takes,
            "passed": self.passed,
        }


class RowBuffer:
    """A sink that keeps rows in the order they came until they are written on (`flush_to`)."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, np.ndarray]] = []

    def append(self, channel_name: str, row: np.ndarray) -> None:
        self.rows.append((channel_name, row))

    def flush_to(self, sink: RowSink) -> None:
        for channel_name, row in self.rows:
            sink.append(channel_name, row)
        self.rows.clear()


@dataclass
class _Stretch:
    """A checked stretch begun in the current chain: where it starts and how it is going."""

    check: PhaseCheck
    index: int  # place of check.first in the task
    end: int  # place of check.last
    take: int  # 0-based, within the take of the stretch before it
    session: SessionSnapshot
    operator: dict[str, Any]
    rows_at: int  # rows held back when it started
    passed: bool = False


class Rehearsal:
    """Runs a session's checked stretches of phases as takes (see the module docstring).

    Call `before_tick` and `after_tick` around every `session.tick()`, and `finish` once the
    script is done. A stretch that fails is performed again from its start, `max_takes` times
    in all (or its check's own `takes`); when those are spent, the stretch before it is
    performed again (its outcome may be what failed: where the loops lie after the winding
    decides the strip), and so on back to the first, `max_retakes` in all for the
    demonstration. A stretch that ends the task is checked `settle_ticks` after the script is
    done, where the task's success is read (a knot can come undone as the jaws open). Rows
    are held back from the first checked stretch until the last has passed (or the retakes
    are spent): a fall-back must be able to undo the stretches that passed. When no retake is
    left, the take that failed stands, and later checks are not made.
    """

    def __init__(
        self,
        session: TeleopSession,
        operator: ScriptedOperator,
        checks: Sequence[PhaseCheck],
        *,
        max_takes: int = MAX_TAKES,
        max_retakes: int = MAX_RETAKES,
        settle_ticks: int = 0,
    ) -> None:
        if max_takes < 1:
            raise ValueError(f"max_takes must be at least 1, got {max_takes}")
        self.session = session
        self.operator = operator
        self.checks = {c.first: c for c in checks}
        if len(self.checks) < len(checks):
            raise ValueError(f"two checks start at the same phase: {[c.first for c in checks]}")
        self.max_takes = max_takes
        self.retakes_left = max_retakes
        self.retakes = 0
        self.failed = False
        self.settle_ticks = settle_ticks  # a stretch ending the task is checked this many ticks
        #   after the script is done, where the task's success is read
        self.done_ticks = 0  # ticks since the script was done (0 while it runs; a retake undoes
        #   its end)
        self._performed: dict[int, int] = {}  # place of a stretch's first phase: performances
        self._outcome: dict[int, tuple[PhaseCheck, bool]] = {}
        self._buffer = RowBuffer()
        self._sink: RowSink | None = None  # the recording's sink while rows are held back
        self._chain: list[_Stretch] = []

    @property
    def takes(self) -> list[Take]:
        """Every checked stretch so far: how often it was performed, and whether it passed."""
        return [
            Take(c.first, c.last, index, self._performed[index], passed)
            for index, (c, passed) in sorted(self._outcome.items())
        ]

    @property
    def rehearsing(self) -> bool:
        """Whether rows are being held back now (a checked stretch has begun)."""
        return bool(self._chain)

    def before_tick(self) -> None:
        """Snapshot the session if a checked stretch starts on this tick."""
        if self.failed or (self._chain and not self._chain[-1].passed):
            return
        name = self.operator.upcoming_phase()
        check = self.checks.get(name) if name is not None else None
        if check is None:
            return
        to_come = self.operator.phases_to_come()
        if check.last not in to_come:
            raise ValueError(f"check of phases {check.first}..{check.last}: no {check.last} after")
        index = len(self.operator.labels)
        if not self._chain:
            self._sink, self.session.sink = self.session.sink, self._buffer
        self._chain.append(
            _Stretch(
                check,
                index,
                index + to_come.index(check.last),
                0,
                self.session.snapshot(),
                self.operator.snapshot(),
                len(self._buffer.rows),
            )
        )
        self._performed[index] = self._performed.get(index, 0) + 1

    def after_tick(self) -> None:
        """When a checked stretch has just ended: go on, or perform it (or one before) again."""
        self.done_ticks = self.done_ticks + 1 if self.operator.done else 0
        if not self._chain:
            return
        top = self._chain[-1]
        if top.passed or len(self.operator.labels) <= top.end:
            return  # between stretches, or still running
        last = not self.operator.phases_to_come()
        if last and (not self.operator.done or self.done_ticks < self.settle_ticks):
            return  # the task's last stretch: checked where its success will be read
        passed = bool(top.check.passes(self.operator.ctx))
        self._outcome[top.index] = (top.check, passed)
        if passed:
            top.passed = True
            if not any(name in self.checks for name in self.operator.phases_to_come()):
                self._release()
            return
        level = len(self._chain) - 1
        while level >= 0 and self._chain[level].take + 1 >= self._takes_of(self._chain[level]):
            level -= 1
        if level < 0 or self.retakes_left <= 0:
            self.failed = True  # this take stands: the task has failed
            self._release()
            return
        again = self._chain[level]
        for later in self._chain[level + 1 :]:  # undone: performed again if `again` passes
            self._outcome.pop(later.index, None)
        del self._chain[level + 1 :]
        del self._buffer.rows[again.rows_at :]
        self.session.restore_snapshot(again.session)
        self.operator.restore(again.operator)
        self.done_ticks = 0
        again.take += 1
        again.passed = False
        self._performed[again.index] += 1
        self.retakes += 1
        self.retakes_left -= 1
        # every retake draws its phases, and all after them, afresh
        self.operator.ctx.take = self.retakes

    @property
    def failed_check(self) -> str | None:
        """The first checked stretch whose last take failed ("first..last" phase names), where
        a failed demonstration ended; None when every check made passed."""
        failed = [t for t in self.takes if not t.passed]
        return f"{failed[0].first}..{failed[0].last}" if failed else None

    def _takes_of(self, stretch: _Stretch) -> int:
        limit = stretch.check.takes
        return self.max_takes if limit is None else min(limit, self.max_takes)

    def finish(self) -> None:
        """Write rows still held back (the script stopped inside a stretch) to the recording."""
        if self._chain:
            top = self._chain[-1]
            if not top.passed:
                self._outcome.setdefault(top.index, (top.check, False))
                self.failed = True
            self._release()

    def _release(self) -> None:
        sink, self.session.sink = self._sink, self._sink
        if sink is not None:
            self._buffer.flush_to(sink)
        self._buffer.rows.clear()
        self._chain.clear()

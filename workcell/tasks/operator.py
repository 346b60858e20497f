"""The scripted operator: plays a task's phases tick by tick through the Phantom devices.

A phase is a generator function `phase(ctx)` that sets `ctx.targets` (the tip pose and gripper
command it wants for each arm) and yields once per 1 ms tick; phases may look at the scene
through `ctx` (like a surgeon looking at the monitor) when they plan their next move. A phase
made of several motions with stops between them (a servo loop, a retry) names them with
`ctx.step(name)`; the steps tile the phase and are recorded as finer labels (`step_labels`,
"phase.step"), a phase without steps being one step. The
operator turns the targets into stylus poses with the inverse of the teleoperation mapping, so
scripted demonstrations reach the workcell exactly as a human's would, tremor included.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workcell.model import ARMS
from workcell.phantom import PhantomSample
from workcell.tasks.variation import PAUSE_RANGE, PRIMITIVE_JITTER, Variation
from workcell.teleop import TeleopSettings, device_pose_for_tip
from workcell.thread_monitor import ThreadLayout
from workcell.workcell import Workcell, mat_to_quat, quat_to_mat

TICK_S = 0.001  # s, one physics step


WAIT = "\0wait"  # `TaskContext.current_step` while the operator waits (no label)


@dataclass
class ArmTarget:
    """Where one arm should be: tip position (3,) m, world-from-tip rotation (3, 3), gripper."""

    position: np.ndarray
    rotation: np.ndarray
    grip_closed: bool = False


@dataclass(frozen=True)
class PhaseLabel:
    """Ground truth of one scripted primitive, for evaluation only."""

    name: str
    start_s: float
    end_s: float

    def to_dict(self) -> dict[str, float | str]:
        return {"name": self.name, "start_s": self.start_s, "end_s": self.end_s}


@dataclass
class TaskContext:
    """What a phase sees and sets."""

    workcell: Workcell
    variation: Variation
    layout: ThreadLayout
    targets: dict[str, ArmTarget]
    time_scale: float = 1.0  # this phase's duration factor (speed and per-primitive jitter)
    notes: dict[str, float] = field(default_factory=dict)  # measurements phases leave behind
    current_step: str = ""  # the step of the current phase ("" until the phase names one)
    take: int = 0  # which take the phases now performed belong to: 0 until `rehearsal.py`
    #   performs a stretch again (then the number of its retake, for it and all after it);
    #   a further take draws from streams of its own (`rng`)

    def step(self, name: str) -> None:
        """The phase's next motion starts now: label it `name` (ground truth only)."""
        self.current_step = name

    def wait(self) -> None:
        """The operator waits now, not moving (say, watching the thread settle): no step label
        until the next `step` or the phase's end, as in the pauses between phases."""
        self.current_step = WAIT

    def rng(self, stream: str) -> np.random.Generator:
        """The demo's random stream for one purpose (`Variation.rng`), drawn afresh in a
        further take."""
        return self.variation.rng(f"{stream}-take{self.take}" if self.take else stream)

    def duration(self, nominal_s: float) -> float:
        """A nominal duration, seconds, at this demonstration's and this phase's speed."""
        return nominal_s * self.time_scale

    def bead_position(self, index: int) -> np.ndarray:
        """(3,) m, world position of bead `index` (1..N) now."""
        return self.workcell.data.xpos[self.layout.bead_bodies[index - 1]].copy()


Phase = Callable[[TaskContext], Iterator[None]]


class ScriptedOperator:
    """Runs phases in order, with a seeded pause between them, recording their labels."""

    def __init__(
        self,
        workcell: Workcell,
        phases: Sequence[tuple[str, Phase]],
        variation: Variation,
        settings: TeleopSettings,
    ) -> None:
        self.settings = settings
        self._anchors = {}
        targets = {}
        for arm in ARMS:
            pos, quat = workcell.tip_pose(arm)
            self._anchors[arm] = (pos.copy(), quat_to_mat(quat))
            targets[arm] = ArmTarget(pos.copy(), quat_to_mat(quat))
        self.ctx = TaskContext(workcell, variation, ThreadLayout.of(workcell), targets)
        self._phases = list(phases)
        self._rng = variation.rng("operator")
        self.labels: list[PhaseLabel] = []
        self.step_labels: list[PhaseLabel] = []
        self._step = ("", 0.0)  # the open step: name, start (s)
        self._tick = -1
        self._current: Iterator[None] | None = None
        self._current_name = ""
        self._current_start = 0.0
        self._pause_left = 0
        self.done = False

    # -- rehearsal (workcell/tasks/rehearsal.py) --------------------------------------------
    def upcoming_phase(self) -> str | None:
        """The name of the phase that starts on the next tick, if one does."""
        if self.done or self._current is not None or self._pause_left > 0 or not self._phases:
            return None
        return self._phases[0][0]

    def phases_to_come(self) -> list[str]:
        """The names of the phases not yet started, in order."""
        return [name for name, _ in self._phases]

    def snapshot(self) -> dict[str, Any]:
        """Everything the script has decided and drawn so far (not the workcell's state),
        taken between phases (a running phase's generator cannot be copied)."""
        if self._current is not None:
            raise RuntimeError("an operator snapshot is taken only between phases")
        ctx = self.ctx
        return copy.deepcopy(
            {
                "targets": ctx.targets,
                "notes": ctx.notes,
                "time_scale": ctx.time_scale,
                "current_step": ctx.current_step,
                "rng": self._rng.bit_generator.state,
                "labels": self.labels,
                "step_labels": self.step_labels,
                "step": self._step,
                "tick": self._tick,
                "phases": self._phases,
                "current_name": self._current_name,
                "current_start": self._current_start,
                "pause_left": self._pause_left,
                "done": self.done,
            }
        )

    def restore(self, snapshot: dict[str, Any]) -> None:
        """Go back to a `snapshot`; a phase running now is dropped (`ctx.take` is the caller's)."""
        s = copy.deepcopy(snapshot)
        ctx = self.ctx
        ctx.targets.clear()
        ctx.targets.update(s["targets"])
        ctx.notes.clear()
        ctx.notes.update(s["notes"])
        ctx.time_scale, ctx.current_step = s["time_scale"], s["current_step"]
        self._rng.bit_generator.state = s["rng"]
        self.labels, self.step_labels, self._step = s["labels"], s["step_labels"], s["step"]
        self._tick, self._phases = s["tick"], s["phases"]
        self._current = None
        self._current_name, self._current_start = s["current_name"], s["current_start"]
        self._pause_left, self.done = s["pause_left"], s["done"]

    def targets_at(self, t: float) -> dict[str, ArmTarget]:
        """The targets for the tick at time t (s); advances the script once per new tick."""
        tick = int(round(t / TICK_S))
        while self._tick < tick:
            self._tick += 1
            if self._tick > 0:  # tick 0: the styluses rest where they engage (at the tips)
                self._advance(self._tick * TICK_S)
        return self.ctx.targets

    def source(self, arm: str) -> Callable[[float], PhantomSample]:
        """The `ScriptedSource` function of one arm's stylus."""

        def read(t: float) -> PhantomSample:
            target = self.targets_at(t)[arm]
            pos, rot = device_pose_for_tip(
                self.settings, self._anchors[arm], (target.position, target.rotation)
            )
            return PhantomSample(pos, mat_to_quat(rot), button=target.grip_closed)

        return read

    def _note_step(self, t: float) -> None:
        """A step named during this tick starts at its beginning (`t` is the tick's time)."""
        if self.ctx.current_step != self._step[0]:
            self._close_step(t)
            self._step = (self.ctx.current_step, t)

    def _close_step(self, t: float) -> None:
        name, start = self._step
        if t > start and name != WAIT:
            label = f"{self._current_name}.{name}" if name else self._current_name
            self.step_labels.append(PhaseLabel(label, start, t))

    def _advance(self, t: float) -> None:
        if self.done:
            return
        if self._pause_left > 0:
            self._pause_left -= 1
            return
        while True:
            if self._current is None:
                if not self._phases:
                    self.done = True
                    return
                self._current_name, phase = self._phases.pop(0)
                self._current_start = t
                jitter = self._rng.uniform(1 - PRIMITIVE_JITTER, 1 + PRIMITIVE_JITTER)
                if self.ctx.take:  # another take: its own duration, from its own stream
                    stream = f"take-{len(self.labels)}-{self._current_name}-{self.ctx.take}"
                    jitter = self.ctx.variation.rng(stream).uniform(
                        1 - PRIMITIVE_JITTER, 1 + PRIMITIVE_JITTER
                    )
                self.ctx.time_scale = jitter / self.ctx.variation.speed
                self.ctx.current_step = ""
                self._step = ("", t)
                self._current = phase(self.ctx)
            try:
                next(self._current)
                self._note_step(t)
                return
            except StopIteration:
                self._close_step(t)
                self.labels.append(PhaseLabel(self._current_name, self._current_start, t))
                self._current = None
                self._pause_left = int(self._rng.uniform(*PAUSE_RANGE) / TICK_S)
                if self._pause_left > 0:
                    self._pause_left -= 1
                    return

"""How one scripted demonstration differs from the next: all of it drawn from one seed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workcell.exact import cos, sin
from workcell.thread_layout import ThreadPose

FRAME_ROTATION_MAX = np.deg2rad(45.0)  # rad, task frame rotation about the vertical
FRAME_OFFSET_MAX = 0.03  # m, task frame displacement on the pad
SPEED_RANGE = (0.7, 1.3)  # overall speed factor (+-30 %)
PRIMITIVE_JITTER = 0.15  # +- fraction of each primitive's duration
VIA_JITTER = 0.002  # m, standard deviation of via-point displacements
TREMOR_RANGE = (0.0001, 0.0003)  # m RMS, physiological tremor of the operator's hand
PAUSE_RANGE = (0.05, 0.4)  # s between primitives
TASK_ORIGIN = (-0.02, -0.01)  # m, the nominal work point the task frame turns about
THREAD_SHIFT_MAX = 0.01  # m, stitch displacement (a 15 cm thread must stay on the pad)
THREAD_TURN_MAX = np.deg2rad(12.0)  # rad, heading change of the thread as laid out


@dataclass(frozen=True)
class Variation:
    """The seeded variation of one demonstration.

    frame_rotation: rad about world z; frame_offset: (2,) m on the pad; speed: overall factor
    (durations are divided by it); tremor_m: RMS tremor, metres.
    """

    seed: int
    frame_rotation: float
    frame_offset: tuple[float, float]
    speed: float
    tremor_m: float
    thread_shift: tuple[float, float] = (0.0, 0.0)
    thread_turn: float = 0.0

    @classmethod
    def from_seed(
        cls,
        seed: int,
        *,
        rotation_max: float = FRAME_ROTATION_MAX,
        offset_max: float = FRAME_OFFSET_MAX,
    ) -> Variation:
        rng = np.random.default_rng([seed, 0])
        angle = rng.uniform(0, 2 * np.pi)
        radius = offset_max * np.sqrt(rng.uniform())
        return cls(
            seed=seed,
            frame_rotation=float(rng.uniform(-rotation_max, rotation_max)),
            frame_offset=(float(radius * cos(angle)), float(radius * sin(angle))),
            speed=float(rng.uniform(*SPEED_RANGE)),
            tremor_m=float(rng.uniform(*TREMOR_RANGE)),
            thread_shift=(
                float(rng.uniform(-THREAD_SHIFT_MAX, THREAD_SHIFT_MAX)),
                float(rng.uniform(-THREAD_SHIFT_MAX, THREAD_SHIFT_MAX)),
            ),
            thread_turn=float(rng.uniform(-THREAD_TURN_MAX, THREAD_TURN_MAX)),
        )

    @classmethod
    def none(cls, seed: int = 0) -> Variation:
        """No variation at all: the nominal task."""
        return cls(seed, 0.0, (0.0, 0.0), 1.0, 0.0)

    def rng(self, stream: str) -> np.random.Generator:
        """An independent random stream for one purpose (so adding one leaves the others)."""
        return np.random.default_rng([self.seed, 1, *stream.encode()])

    def to_world(self, xy: tuple[float, float] | np.ndarray) -> np.ndarray:
        """A point of the nominal task (world x, y metres) in this demo's task frame, (2,).

        The frame turns by `frame_rotation` about TASK_ORIGIN and moves by `frame_offset`.
        """
        c, s = cos(self.frame_rotation), sin(self.frame_rotation)
        x, y = float(xy[0]) - TASK_ORIGIN[0], float(xy[1]) - TASK_ORIGIN[1]
        return np.array(
            [
                TASK_ORIGIN[0] + c * x - s * y + self.frame_offset[0],
                TASK_ORIGIN[1] + s * x + c * y + self.frame_offset[1],
            ]
        )

    def thread_pose(self, nominal: ThreadPose) -> ThreadPose:
        """Where this demo's thread lies: the nominal layout shifted and turned a little."""
        return ThreadPose(
            nominal.x + self.thread_shift[0],
            nominal.y + self.thread_shift[1],
            nominal.heading + self.thread_turn,
        )

    def heading(self, nominal: float) -> float:
        """A nominal heading (rad about z) in the world."""
        return nominal + self.frame_rotation

    def to_dict(self) -> dict[str, float | int | list[float]]:
        return {
            "seed": self.seed,
            "frame_rotation_rad": self.frame_rotation,
            "frame_offset_m": list(self.frame_offset),
            "speed": self.speed,
            "tremor_m": self.tremor_m,
            "thread_shift_m": list(self.thread_shift),
            "thread_turn_rad": self.thread_turn,
        }

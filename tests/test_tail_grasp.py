"""The tail grasp turns the wound jaws back and forth, not on round (`knot_phases.grasp_tail`):
the loop grips the jaws, so every turn of them about their axis winds it on or off."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from workcell.demo import perform_demo
from workcell.recording import load_recording
from workcell.tasks.library import TASKS, TaskSpec
from workcell.tasks.operator import TaskContext
from workcell.workcell import quat_to_mat

SEED = 0  # knot1's first take: before the change the right jaws turned 2.35 rad one way
TRACKING = 0.25  # rad the measured tip may turn beyond its target (the thread drags the jaws)


def _up_to_the_tail_grasp() -> TaskSpec:
    def evaluate(ctx: TaskContext) -> dict[str, Any]:
        return {
            "success": True,
            "threaded": int(ctx.notes.get("threaded_determinant", 0)),
            "turned_rad": float(ctx.notes["wound_turned"]),
        }

    return TaskSpec(
        "knot1_tail_grasp",
        "knot1 up to the end of its tail grasp",
        lambda: TASKS["knot1"].phases()[:6],
        evaluate,
    )


def _heading(quats: np.ndarray) -> np.ndarray:
    """Heading (rad about z, unwrapped) of the tip frame's x axis, from (N, 4) wxyz quaternions."""
    x_axes = np.array([quat_to_mat(q)[:, 0] for q in quats])
    return np.unwrap(np.arctan2(x_axes[:, 1], x_axes[:, 0]))


def test_the_wound_jaws_end_within_a_quarter_turn_of_their_heading(tmp_path: Path) -> None:
    result = perform_demo(_up_to_the_tail_grasp(), SEED, tmp_path)
    rec = load_recording(result.path)
    phase = next(p for p in rec.metadata.labels["phases"] if p["name"] == "grasp_tail")
    t = rec.samples.t
    during = (t >= phase["start_s"]) & (t <= phase["end_s"])
    heading = _heading(rec.samples.field("right/tip_quat")[during])
    # the line-up and the corrections each take whichever of three equivalent turns brings the
    # jaws back nearest their heading: commanded, never more than a quarter turn from it
    assert abs(result.metrics["turned_rad"]) <= np.pi / 2 + 1e-9
    assert np.abs(heading - heading[0]).max() < np.pi / 2 + TRACKING
    assert result.metrics["threaded"] >= 3  # the tail taken through the loop

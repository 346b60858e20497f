"""The winding starts where the winder's wrist allows (`primitives.wind`): on the way to the
circle's start its roll joint is not driven into its stop, so the tip stays on its path, clear
of the wound jaws."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from workcell.demo import perform_demo
from workcell.recording import load_recording
from workcell.tasks import primitives as p
from workcell.tasks.library import TASKS, TaskSpec
from workcell.tasks.operator import TaskContext

SEED = 8  # knot1's varied scene where the nominal start asks the roll for 5.4 rad (stop: 4.7)


def _up_to_the_winding() -> TaskSpec:
    def evaluate(ctx: TaskContext) -> dict[str, Any]:
        return {
            "success": p.held_bead(ctx, "left") is not None,
            "start_shift_rad": float(ctx.notes["winding_start_shift"]),
        }

    return TaskSpec(
        "knot1_winding",
        "knot1 up to the end of its winding",
        lambda: TASKS["knot1"].phases()[:5],
        evaluate,
    )


def test_the_circle_starts_where_the_roll_joint_stays_off_its_stop(tmp_path: Path) -> None:
    result = perform_demo(_up_to_the_winding(), SEED, tmp_path)
    rec = load_recording(result.path)
    wind = next(ph for ph in rec.metadata.labels["phases"] if ph["name"] == "wind")
    t = rec.samples.t
    way = (t > wind["start_s"]) & (t < wind["start_s"] + 1.0)  # to the start, and on
    limited = np.ravel(rec.samples.field("left/limited"))[way]
    # the start moved on round the circle. Before it did (commit 53baaed), the left's target
    # was clamped for 46 % of this second and the tips came within 3.6 mm, at up to 0.67 N
    assert 0.3 < result.metrics["start_shift_rad"] <= p.WIND_START_SHIFT
    assert limited.mean() < 0.02
    tips = rec.samples.field("left/tip_pos")[way] - rec.samples.field("right/tip_pos")[way]
    assert np.linalg.norm(tips[:, :2], axis=1).min() > 0.005  # m
    force = np.linalg.norm(rec.samples.field("left/force")[way], axis=1)
    assert force.max() < 0.5  # N

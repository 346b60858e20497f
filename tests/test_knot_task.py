"""End-to-end: the scripted instrument tie through the Phantom devices ties a knot."""

from __future__ import annotations

import pytest

from workcell.demo import run_demo
from workcell.recording.reader import load_recording

KNOT_PHASES = [
    "place_jaws",
    "grasp",
    "lift",
    "press_jaws",
    "wind",
    "grasp_tail",
    "pull_through",
    "tighten",
    "release",
]


@pytest.mark.xfail(
    strict=True,
    reason=(
        "seed 0 winds 1.45 turns (bar 1.5) and ties no knot; knot2 ties in 2 of seeds 0-7 "
        "(Dec 2026): the loops often ride up the withdrawing jaws instead of onto the tail"
    ),
)
def test_knot2_demo_ties_a_knot_with_phases_in_order(tmp_path) -> None:
    result = run_demo("knot2", 0, tmp_path)
    assert result.metrics["winding_turns"] >= 1.5
    assert result.metrics["knotted"], result.metrics
    assert result.success
    phases = load_recording(result.path).metadata.labels["phases"]
    assert [phase["name"] for phase in phases] == KNOT_PHASES

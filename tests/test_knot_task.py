"""End-to-end: the scripted instrument tie through the Phantom devices ties a knot."""

from __future__ import annotations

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


def test_knot2_demo_ties_a_knot_with_phases_in_order(tmp_path) -> None:
    result = run_demo("knot2", 0, tmp_path)
    assert result.metrics["winding_turns"] >= 1.5
    assert result.metrics["knotted"], result.metrics
    assert result.success
    # the tail was threaded through the coil when taken (a coil of two throws: 5 or 7)
    assert result.metrics["threaded_determinant_at_tail_grasp"] in (5, 7)
    phases = load_recording(result.path).metadata.labels["phases"]
    assert [phase["name"] for phase in phases] == KNOT_PHASES


def test_knot1_demo_ties_a_single_throw(tmp_path) -> None:
    result = run_demo("knot1", 12, tmp_path)  # ties at its first take (docs/demonstrations.md)
    assert result.metrics["winding_turns"] >= 0.75
    assert result.metrics["knotted"], result.metrics
    assert result.success
    assert result.metrics["threaded_determinant_at_tail_grasp"] == 3  # through the one loop

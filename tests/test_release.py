"""Letting go keeps the knot (`knot_phases.let_go`, and the holder's let-go of the tail): each
instrument opens and draws back along its shaft. Rising straight up, the open jaws and the
inclined shaft lifted the thread they lay against."""

from __future__ import annotations

from pathlib import Path

from workcell.demo import run_demo
from workcell.knot_check import close_through_pad, knot_determinant
from workcell.recording import load_recording
from workcell.replay import recorded_workcell, restore_state_row
from workcell.thread_monitor import ThreadLayout

# knot1's first take: the knot is closed round the held tail when the release starts; rising
# straight up, the instruments pulled it open (determinant 3 -> 1; docs/demonstrations.md)
SEED = 2


def _determinant_at(path: Path, time_s: float) -> int:
    """The knot determinant of the thread in the recording's state row nearest `time_s` (s)."""
    rec = load_recording(path)
    workcell = recorded_workcell(rec)
    restore_state_row(workcell, rec, time_s)
    return knot_determinant(close_through_pad(ThreadLayout.of(workcell).nodes(workcell)))


def test_the_knot_held_when_the_release_starts_holds_after_it(tmp_path: Path) -> None:
    result = run_demo("knot1", SEED, tmp_path, max_takes=1)
    phases = load_recording(result.path).metadata.labels["phases"]
    release = next(p for p in phases if p["name"] == "release")
    assert _determinant_at(result.path, release["start_s"]) == 3  # tied, still held
    assert result.metrics["knot_determinant"] == 3  # and so after letting go
    assert result.success

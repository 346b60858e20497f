"""Reading a recorded tie back (`workcell.tie_stages`): the knot samples restored at the end
of each step from the tail grasp on."""

from __future__ import annotations

from pathlib import Path

import pytest

from workcell.exceptions import InputError
from workcell.recording import load_recording
from workcell.thread_monitor import JAW_LENGTH
from workcell.tie_stages import TIE_STEPS, read_tie_stages

SAMPLES = Path(__file__).resolve().parents[1] / "recordings" / "samples"


def test_a_single_throw_that_ties_is_threaded_at_every_step_with_its_tail_held_mid_jaws() -> None:
    # knot1 seed 12 ties at its first take; the wound jaws took bead 79 6.5 mm from their
    # pivot, away from the ends where a strip sweeps a tail out (docs/demonstrations.md)
    readings = read_tie_stages(load_recording(SAMPLES / "knot1_seed0012.mcap"))
    assert [r.step for r in readings] == list(TIE_STEPS)
    assert all(r.threaded_determinant == 3 for r in readings)
    # the thread itself is knotted once the loop is off the jaws onto the tail, not at the fork
    knotted = {r.step: r.knotted for r in readings}
    assert not knotted["pull_through.fork"]
    assert knotted["pull_through.strip"] and knotted["tighten.pull"]
    grasp = readings[0]
    assert grasp.wound_beads == (79,)
    assert grasp.holder_beads == (76,)  # KNOT_GRASP_BEAD, held since the first grasp
    assert grasp.tail_depth_m is not None
    assert 0.005 < grasp.tail_depth_m < 0.008
    assert all(r.tail_depth_m is not None and r.tail_depth_m < JAW_LENGTH for r in readings)
    times = [r.time_s for r in readings]
    assert times == sorted(times)
    # once the holder let go of the tail its jaws are empty until the standing strand
    assert readings[1].holder_beads == ()
    assert readings[-1].holder_beads and max(readings[-1].holder_beads) < 60


def test_two_throws_read_as_threaded_through_both_loops() -> None:
    readings = read_tie_stages(load_recording(SAMPLES / "knot2_seed0001.mcap"))
    assert readings[0].threaded_determinant == 5  # a surgeon's knot, not a single trefoil
    assert 79 in readings[0].wound_beads


def test_a_recording_without_a_tie_is_refused_by_name() -> None:
    path = SAMPLES / "handover_seed0000.mcap"
    with pytest.raises(InputError, match="handover_seed0000.mcap: no step labels of a tie"):
        read_tie_stages(load_recording(path))
    with pytest.raises(InputError, match="no step labels"):
        read_tie_stages(load_recording(SAMPLES / "knot1_seed0012.mcap").without_labels())

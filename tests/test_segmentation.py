"""Boundary detection: planted boundaries, a smooth segment, label stripping, the handover F1."""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np
import pytest

from learning.boundary_metrics import score_boundaries
from learning.library import closed_jaws
from learning.segmentation import detect_boundaries, grip_events

RATE_HZ = 500.0
SAMPLES = Path(__file__).resolve().parents[1] / "recordings" / "samples"


def _smoothstep_path(plan: list[tuple[float, np.ndarray]], rng: np.random.Generator):
    """Rest-to-rest straight moves (duration s, displacement m) with 0.2 mm tremor, and times."""
    pieces = [np.zeros((1, 3))]
    for duration, step in plan:
        s = np.linspace(0.0, 1.0, int(duration * RATE_HZ) + 1)[1:]
        s = s * s * (3 - 2 * s)
        pieces.append(pieces[-1][-1] + s[:, None] * step)
    pos = np.concatenate(pieces)
    t = np.arange(len(pos)) / RATE_HZ
    tremor = 2e-4 * np.sin(2 * np.pi * 10.0 * t)[:, None] * rng.normal(size=3)
    return t, pos + tremor


def test_planted_pauses_found_within_150_ms_and_none_inside_a_move():
    rng = np.random.default_rng(3)
    still = np.zeros(3)
    plan = [
        (0.5, still),
        (1.2, np.array([0.05, 0.0, 0.0])),
        (0.3, still),
        (0.9, np.array([0.0, 0.04, 0.01])),
        (0.2, still),
        (1.5, np.array([-0.03, -0.02, 0.0])),  # one smooth move: no boundary inside
        (0.5, still),
    ]
    t, pos = _smoothstep_path(plan, rng)
    idle = np.tile([0.1, 0.0, 0.0], (len(t), 1))
    truth = np.cumsum([d for d, _ in plan])[:-1]  # every change between moving and resting
    seg = detect_boundaries(t, [pos, idle])
    score = score_boundaries(seg.boundaries, truth)
    assert score.true_positives == len(truth), (seg.boundaries, truth)
    assert score.detected == len(truth), (
        seg.boundaries
    )  # nothing inside the 1.5 s move or the rests


def test_a_prefix_is_cut_the_same_whatever_follows_it():
    """Two demonstrations alike for 6 s, one then making a move ten times faster: the still
    speed comes from the demonstration so far, so the first 6 s are cut alike (a threshold from
    the whole recording made the slow moves of the second one still: two recordings that start
    alike were read as different primitives there)."""
    slow = [
        (0.5, np.zeros(3)),
        (1.5, np.array([0.02, 0.0, 0.0])),
        (0.3, np.zeros(3)),
        (1.5, np.array([0.0, 0.02, 0.0])),
        (0.3, np.zeros(3)),
        (1.5, np.array([-0.02, 0.0, 0.0])),
        (0.4, np.zeros(3)),
    ]
    t_a, pos_a = _smoothstep_path(
        [*slow, (0.5, np.array([0.0, 0.0, 0.02]))], np.random.default_rng(6)
    )
    t_b, pos_b = _smoothstep_path(
        [*slow, (0.5, np.array([0.0, 0.0, 0.4]))], np.random.default_rng(6)
    )
    cut_a = detect_boundaries(t_a, [pos_a]).boundaries
    cut_b = detect_boundaries(t_b, [pos_b]).boundaries
    prefix = 5.5  # s: the low-pass filter's reach before the moves part at 6.0 s stays clear
    truth = np.cumsum([d for d, _ in slow])[:-1]
    np.testing.assert_allclose(cut_a[cut_a < prefix], cut_b[cut_b < prefix], atol=1e-9)
    truth = truth[truth < prefix]
    assert score_boundaries(cut_b[cut_b < prefix], truth).true_positives == len(truth)


def _jaws(t: np.ndarray, ramps: list[tuple[float, float]], start: float) -> np.ndarray:
    """A jaw opening from `start`, ramping over 0.2 s to each (time s, level) in turn."""
    g = np.full(len(t), start)
    for t0, level in ramps:
        frm = g[np.searchsorted(t, t0)]
        s = np.clip((t - t0) / 0.2, 0.0, 1.0)
        g = np.where(t >= t0, frm + s * (level - frm), g)
    return g


def test_a_prefix_reads_the_jaws_the_same_whatever_follows_it():
    """The jaws' closed and open levels come from the demonstration so far: a demonstration
    that later opens its jaws wide has the same grip events and jaw states before that as one
    that does not (with levels from the whole recording its first opening, to 0.55 of 0.95,
    never crossed half-way plus hysteresis, and twins that start alike were read apart)."""
    t, pos = _smoothstep_path(
        [(1.0, np.zeros(3)), (2.0, np.array([0.03, 0.0, 0.0])), (4.0, np.zeros(3))],
        np.random.default_rng(2),
    )
    early = [(1.0, 0.55), (3.0, 0.02)]
    narrow = _jaws(t, [*early, (5.5, 0.55)], start=0.02)
    wide = _jaws(t, [*early, (5.5, 0.95)], start=0.02)
    prefix = 5.4  # s, before the openings part
    (c_a, o_a), (closings, openings) = grip_events(t, narrow), grip_events(t, wide)
    np.testing.assert_array_equal(c_a[c_a < prefix], closings[closings < prefix])
    np.testing.assert_array_equal(o_a[o_a < prefix], openings[openings < prefix])
    assert np.abs(openings[openings < prefix] - 1.0).max() < 0.02, openings
    assert np.abs(closings[closings < prefix] - 3.2).max() < 0.02, closings
    inside = t < prefix
    assert np.array_equal(closed_jaws(t, narrow)[inside], closed_jaws(t, wide)[inside])
    assert closed_jaws(t, wide)[t < 0.9].all()  # closed before the first move, as it leaves
    assert not closed_jaws(t, wide)[(t > 1.3) & (t < 2.9)].any()
    # jaws that never move 0.2 are read against the opening's own scale (0 closed, 1 open)
    assert closed_jaws(t, 0.05 + 0.04 * np.sin(t)).all()
    assert not closed_jaws(t, np.full(len(t), 0.8)).any()


def test_a_correction_between_two_stops_is_no_primitive_but_a_short_move_is():
    """Between two moves of 4 cm, a 3 mm nudge (an aim, a servo step) with a stop either side is
    part of the stop (the two dwells are one); an 8 mm move in its place is a primitive."""
    rest = (0.4, np.zeros(3))

    def plan(middle: np.ndarray) -> list[tuple[float, np.ndarray]]:
        return [
            rest,
            (1.0, np.array([0.04, 0.0, 0.0])),
            rest,
            (0.5, middle),
            rest,
            (1.0, np.array([0.0, 0.04, 0.0])),
            rest,
        ]

    nudge = np.array([0.0, 0.0, 0.003])
    t, pos = _smoothstep_path(plan(nudge), np.random.default_rng(8))
    ends = np.cumsum([d for d, _ in plan(nudge)])[:-1]
    seg = detect_boundaries(t, [pos])
    truth = np.delete(ends, [2, 3])  # the nudge's start and end
    assert score_boundaries(seg.boundaries, truth).true_positives == len(truth), seg.boundaries
    assert len(seg.boundaries) == len(truth), seg.boundaries
    kept = detect_boundaries(t, [pos], min_move_m=0.0).boundaries
    assert score_boundaries(kept, ends).true_positives == len(ends), kept

    t, pos = _smoothstep_path(plan(np.array([0.0, 0.0, 0.008])), np.random.default_rng(8))
    moved = detect_boundaries(t, [pos]).boundaries
    assert score_boundaries(moved, ends).true_positives == len(ends), moved


def test_gripper_opening_is_a_boundary_and_closing_hold_ends_between_settle_and_restart():
    rng = np.random.default_rng(4)
    plan = [(1.0, np.array([0.03, 0.0, 0.0])), (1.0, np.zeros(3)), (1.0, np.array([0, 0, 0.02]))]
    t, pos = _smoothstep_path(plan, rng)
    grip = np.full(len(t), 0.55)
    close = (t >= 1.05) & (t < 1.25)
    grip[close] = 0.55 - (t[close] - 1.05) / 0.2 * 0.53
    grip[t >= 1.25] = 0.02
    seg = detect_boundaries(t, [pos], grips=[grip])
    # Move ends at 1.0 (dropped: the jaws close in the dwell), hold end between 1.25 and 2.0.
    assert not np.any(np.abs(seg.boundaries - 1.0) < 0.05), seg.boundaries
    assert "grip_closed" in seg.kinds
    closed = seg.boundaries[list(seg.kinds).index("grip_closed")]
    assert 1.25 <= closed <= 2.0
    assert np.any(np.abs(seg.boundaries - 2.0) < 0.15)


def test_a_closing_while_moving_is_no_boundary():
    """Jaws that close while the arm travels (readied on the way, as the knot's wound jaws are
    on their way to the pad) end no primitive: the boundaries are the move's ends only."""
    plan = [(0.5, np.zeros(3)), (1.5, np.array([0.04, 0.0, 0.0])), (0.6, np.zeros(3))]
    t, pos = _smoothstep_path(plan, np.random.default_rng(5))
    grip = _jaws(t, [(1.0, 0.02)], start=0.55)  # closed from 1.2 s, in mid-move
    seg = detect_boundaries(t, [pos], grips=[grip])
    assert np.abs(seg.cues["grip_closed"] - 1.2).min() < 0.02, seg.cues  # seen, as a cue
    truth = np.array([0.5, 2.0])
    score = score_boundaries(seg.boundaries, truth)
    assert (score.true_positives, score.detected) == (2, 2), seg.boundaries


def test_a_slow_move_starts_where_its_speed_begins_to_rise():
    """After a fast move that sets the still speed, a slow move (18 mm in 2.5 s, the knot's
    strip) crosses that speed about 0.4 s after it starts; its restart is walked back to where
    the speed began to rise, within the 150 ms tolerance."""
    plan = [
        (0.4, np.zeros(3)),
        (0.8, np.array([0.06, 0.0, 0.0])),
        (0.6, np.zeros(3)),
        (2.5, np.array([0.0, 0.018, 0.0])),
        (0.5, np.zeros(3)),
    ]
    t, pos = _smoothstep_path(plan, np.random.default_rng(9))
    seg = detect_boundaries(t, [pos])
    slow_start = 1.8
    restarts = seg.cues["restart"]
    crossing = restarts[np.argmin(np.abs(restarts - slow_start))]
    assert crossing - slow_start > 0.25, restarts  # the still-speed crossing is late ...
    found = seg.boundaries[np.argmin(np.abs(seg.boundaries - slow_start))]
    assert abs(found - slow_start) < 0.15, seg.boundaries  # ... the boundary is not
    assert seg.kinds[list(seg.boundaries).index(found)] == "restart"


def test_smooth_circle_has_no_boundaries():
    t = np.arange(0.0, 6.0, 1.0 / RATE_HZ)
    pos = 0.03 * np.stack([np.cos(t), np.sin(t), 0.1 * t], axis=1)
    seg = detect_boundaries(t, [pos])
    assert seg.boundaries.tolist() == [0.0]  # moving from the first sample: only the start


def _fields(rec):
    s = rec.samples
    arms = ("left", "right")
    return (
        s.t,
        [s.field(f"{a}/tip_pos") for a in arms],
        [s.field(f"{a}/grip") for a in arms],
        [s.field(f"{a}/force") for a in arms],
    )


def _truth(rec) -> np.ndarray:
    return np.unique([p[k] for p in rec.metadata.labels["phases"] for k in ("start_s", "end_s")])


def test_label_stripping_gives_identical_boundaries():
    from workcell.recording import load_recording

    rec = load_recording(SAMPLES / "handover_seed0000.mcap")
    t, pos, grips, forces = _fields(rec)
    a = detect_boundaries(t, pos, grips=grips, forces=forces)
    t, pos, grips, forces = _fields(rec.without_labels())
    b = detect_boundaries(t, pos, grips=grips, forces=forces)
    np.testing.assert_array_equal(a.boundaries, b.boundaries)
    assert a.kinds == b.kinds


@pytest.mark.parametrize("pattern", ["handover_seed*.mcap", "handover_back_seed*.mcap"])
def test_handover_samples_reach_boundary_f1_0_8_within_150_ms(pattern):
    from workcell.recording import load_recording

    files = sorted(glob.glob(str(SAMPLES / pattern)))
    assert files
    total = None
    for f in files:
        rec = load_recording(f)
        t, pos, grips, forces = _fields(rec.without_labels())
        found = detect_boundaries(t, pos, grips=grips, forces=forces).boundaries
        score = score_boundaries(found, _truth(rec), tolerance_s=0.15)
        total = score if total is None else total + score
    assert total is not None
    assert total.f1 >= 0.8, total


def test_handoff_between_arms_is_a_boundary_without_a_common_dwell() -> None:
    """The left arm moves for 1 s and stops just as the right arm starts its own 1 s move: at
    no moment are both still, so only the handoff cue (an option, off by default) can cut
    there."""
    rng = np.random.default_rng(6)
    still = np.zeros(3)
    t, left = _smoothstep_path([(0.5, still), (1.0, np.array([0.04, 0.0, 0.0])), (1.5, still)], rng)
    _, right = _smoothstep_path(
        [(1.45, still), (1.0, np.array([0.0, -0.04, 0.01])), (0.55, still)], rng
    )
    seg = detect_boundaries(t, [left, right], handoffs=True)
    near = np.abs(seg.boundaries - 1.5)
    assert near.min() <= 0.15, seg.boundaries
    assert seg.kinds[int(np.argmin(near))] == "handoff"
    # the motions' own ends are found too: 0.5 s (left starts) and 2.45 s (right stops)
    assert score_boundaries(seg.boundaries, np.array([0.5, 1.5, 2.45])).f1 == 1.0
    plain = detect_boundaries(t, [left, right])
    assert np.abs(plain.boundaries - 1.5).min() > 0.15

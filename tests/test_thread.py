"""The suture thread's bars: stretch, grasp and pull on both grippers, winding, no pass-through.

Scenario runs are shared between tests through module-scoped fixtures (the whole file runs in
well under a minute and a half on two shared cores).
"""

from __future__ import annotations

import numpy as np
import pytest

from workcell import thread_scenarios as ts
from workcell.winding import winding_turns
from workcell.workcell import Workcell

PULL_BEAD = 40  # mid-thread, 75 mm from the stitch
PULL_FORCE = 2.05  # N held by the force loop: the stretch bar is at 2 N, the grasp bar at 1.5 N
HOLD_TIME = 1.0  # s
MAX_SLIP = 1e-3  # m/s, the bar for a held thread
MAX_STRETCH = 0.02  # strain at 2 N, the bar
WINDING_BAR = 1.5  # turns around the other instrument's jaws, the bar


@pytest.fixture(scope="module", params=["left", "right"])
def pull(request: pytest.FixtureRequest) -> tuple[ts.PullResult, ts.ThreadMonitor]:
    w = Workcell()
    monitor = ts.ThreadMonitor(w)
    grasp = ts.grasp_thread(monitor, request.param, PULL_BEAD)
    return ts.pull_until(monitor, grasp, PULL_FORCE, hold_time=HOLD_TIME), monitor


@pytest.fixture(scope="module")
def winding() -> tuple[ts.WindingResult, ts.ThreadMonitor]:
    w = Workcell()
    monitor = ts.ThreadMonitor(w)
    return ts.wind_around(monitor, "left", "right", 1.85), monitor


def test_grasped_thread_holds_1_5_n_for_1_s_with_slip_under_1_mm_per_s(pull) -> None:
    result, _ = pull
    assert result.hold_time >= 1.0
    assert result.min_force >= 1.5
    assert result.slip_speed <= MAX_SLIP


def test_thread_stretches_less_than_2_percent_at_2_n(pull) -> None:
    result, _ = pull
    assert result.mean_force >= 2.0 - 0.03  # the force loop settles within 1.5 %
    assert result.max_stretch < MAX_STRETCH


def test_pulled_thread_stays_out_of_pad_and_jaws(pull) -> None:
    _, monitor = pull
    assert not monitor.passed_through_pad, f"lowest bead centre {monitor.min_bead_z * 1e3:.2f} mm"
    assert monitor.bead_in_jaw == 0
    assert monitor.segment_through_jaw == 0


def test_winding_reaches_1_5_turns_without_pass_through(winding) -> None:
    result, monitor = winding
    assert result.final_turns >= WINDING_BAR, monitor.turns[-20:]
    assert monitor.bead_in_jaw == 0
    assert monitor.segment_through_jaw == 0
    assert monitor.winding_jumps == 0


def test_wound_loops_stay_on_the_jaws_after_the_motion_stops(winding) -> None:
    result, _ = winding
    assert result.final_turns >= 0.95 * result.peak_turns


def test_winding_keeps_the_thread_above_the_pad(winding) -> None:
    result, _ = winding
    assert not result.passed_through_pad, f"lowest bead centre {result.min_bead_z * 1e3:.2f} mm"


def test_winding_turns_counts_a_helix_around_the_axis() -> None:
    phi = np.linspace(0.0, 2 * np.pi * 1.75, 200)
    helix = np.column_stack([0.002 * np.cos(phi), 0.002 * np.sin(phi), 0.004 * phi / phi[-1]])
    nodes = np.vstack([[0.05, 0.0, 0.0], helix, [0.0, 0.05, 0.01]])
    turns = winding_turns(nodes, np.zeros(3), np.array([0.0, 0.0, 1.0]), axial_range=(0.0, 0.01))
    assert turns == pytest.approx(1.75, abs=0.02)


def test_jaw_shape_tells_a_chord_through_the_jaws_from_one_around_them(workcell) -> None:
    from workcell.thread_monitor import (
        JAW_CORE_MARGIN,
        chord_points,
        inside_closed_jaws,
        jaw_frames,
    )

    jaws = jaw_frames(workcell, "right")
    upper = jaws[0]
    mid = upper.origin + upper.rotation @ [0.0, 0.0, 0.005]  # halfway along the jaws
    across = upper.rotation[:, 0]  # a chord straight through the jaws, sideways
    through = np.array([mid - 0.003 * across, mid + 0.003 * across])
    r = 0.0014 + 0.0004 + 0.0002  # bead centres just outside the back
    out_y = upper.rotation[:, 1]
    around = np.array([mid + r * out_y, mid + r * (np.cos(0.6) * out_y + np.sin(0.6) * across)])
    assert inside_closed_jaws(chord_points(through).reshape(-1, 3), upper, JAW_CORE_MARGIN).any()
    assert not inside_closed_jaws(chord_points(around).reshape(-1, 3), upper, JAW_CORE_MARGIN).any()

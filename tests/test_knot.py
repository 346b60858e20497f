"""The knot check: knot determinants of closed curves and of open strands closed through the pad.

The scripted instrument tie (tie_knot) is not written yet; see the report of December 2026.
"""

from __future__ import annotations

import numpy as np
import pytest

from workcell.knot_check import (
    PROJECTIONS,
    close_through_pad,
    knot_determinant,
    thread_is_knotted,
    threaded_determinant,
)
from workcell.thread_monitor import ThreadLayout

T = np.linspace(0.0, 2 * np.pi, 300, endpoint=False)
TREFOIL = np.column_stack(
    [np.sin(T) + 2 * np.sin(2 * T), np.cos(T) - 2 * np.cos(2 * T), -np.sin(3 * T)]
)


def overhand_strand() -> np.ndarray:
    """An open overhand knot 4 mm above the pad: a trefoil cut at its lowest point, with tails."""
    k = int(np.argmin(TREFOIL[:, 2]))
    knot = np.roll(TREFOIL, -k, axis=0) * 0.003 + [0.0, 0.0, 0.004]
    return np.vstack([knot[0] + [-0.03, 0.0, -0.0036], knot, knot[-1] + [0.03, 0.0, -0.0036]])


def helix_strand() -> np.ndarray:
    """Two loops of a horizontal helix, not pierced by the strand: many crossings, no knot."""
    phi = np.linspace(0.0, 4 * np.pi, 200)
    helix = np.column_stack(
        [phi / (4 * np.pi) * 0.01, 0.003 * np.cos(phi), 0.004 + 0.003 * np.sin(phi)]
    )
    return np.vstack([[-0.03, 0.003, 0.0004], helix, [0.04, 0.003, 0.0004]])


@pytest.mark.parametrize("view", PROJECTIONS)
def test_determinant_of_closed_knots_matches_the_knot_table(view) -> None:
    circle = np.column_stack([np.cos(T), np.sin(T), 0.1 * np.sin(5 * T)])
    torus_2_5 = np.column_stack(
        [(2 + np.cos(5 * T)) * np.cos(2 * T), (2 + np.cos(5 * T)) * np.sin(2 * T), np.sin(5 * T)]
    )
    assert knot_determinant(circle, view=view) == 1
    assert knot_determinant(TREFOIL, view=view) == 3
    assert knot_determinant(torus_2_5, view=view) == 5


def test_open_overhand_on_the_pad_is_knotted() -> None:
    strand = overhand_strand()
    assert [knot_determinant(close_through_pad(strand), view=v) for v in PROJECTIONS] == [3] * 3
    assert thread_is_knotted(strand)


def test_wound_but_unpierced_strand_is_not_knotted() -> None:
    strand = helix_strand()
    loop = close_through_pad(strand)
    assert len(loop) == len(strand) + 2
    assert not thread_is_knotted(strand)


def test_thread_at_rest_in_the_workcell_is_not_knotted(workcell) -> None:
    assert not thread_is_knotted(ThreadLayout.of(workcell).nodes(workcell))


def _loop_round_jaws(turns: float, tail_z: float) -> np.ndarray:
    """A strand from the stitch along the pad, `turns` turns 3 mm round a vertical jaw axis at
    the origin (5-7 mm up), out to a holder 30 mm away and back as the tail into the jaws, held
    on their axis `tail_z` m up. The last row is the held bead."""
    phi = np.linspace(0.0, 2 * np.pi * turns, int(60 * turns))
    rise = 0.002 * phi / (2 * np.pi * max(turns, 1e-9))
    coil = np.column_stack([0.003 * np.cos(phi), 0.003 * np.sin(phi), 0.005 + rise])
    stitch = [[-0.05, 0.0, 0.0], [-0.02, 0.0, 0.0004], [0.003, -0.004, 0.004]]
    holder = [[0.01, 0.03, 0.006], [0.02, 0.02, 0.003]]
    tail = [[0.008, 0.002, tail_z], [0.0, 0.0, tail_z]]
    return np.vstack([stitch, coil, holder, tail])


def test_a_tail_held_below_a_loop_round_the_jaws_is_threaded_through_it() -> None:
    pivot, axis = np.array([0.0, 0.0, 0.010]), np.array([0.0, 0.0, -1.0])
    wound = _loop_round_jaws(1.0, 0.002)
    assert threaded_determinant(wound, len(wound) - 1, pivot, axis) == 3  # one throw ties
    assert not thread_is_knotted(wound)  # not yet: the loop is still on the jaws
    # no loop round the jaws, or the tail taken above the loop: stripping ties nothing
    bare = _loop_round_jaws(0.0, 0.002)
    assert threaded_determinant(bare, len(bare) - 1, pivot, axis) == 1
    above = _loop_round_jaws(1.0, 0.009)
    assert threaded_determinant(above, len(above) - 1, pivot, axis) == 1
    coil = _loop_round_jaws(2.0, 0.002)  # two throws: a knot too, another one
    assert threaded_determinant(coil, len(coil) - 1, pivot, axis) not in (1, 3)

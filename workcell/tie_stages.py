"""How far a recorded instrument tie got: at the end of each scripted step after the winding,
whether the tail the wound jaws hold is threaded through the loops, and where they hold it.

Evaluation only (docs/demonstrations.md, "Reading a tie back"): it reads a recording's
scripted step labels and its simulation state rows (the `states` channel), which the learning
side never reads. The threading proxy is `knot_check.threaded_determinant` at the bead
furthest along the thread that the wound jaws hold: above 1 (3 for a single throw, 5 for the
two of `knot2` on its sample) means stripping the loops there would tie, 1 that it would
not, 0 that those jaws hold no bead. Depths are metres along the jaws from their pivot (the
jaw ends are at `thread_monitor.JAW_LENGTH`). A step performed more than once (tail grasps,
strips) is read at the end of its last instance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from workcell.exact import dot
from workcell.exceptions import InputError
from workcell.knot_check import thread_is_knotted, threaded_determinant
from workcell.recording import Recording
from workcell.replay import recorded_workcell, restore_state_row
from workcell.thread_monitor import ThreadLayout, beads_between_jaws, winding_axis

# The steps of `workcell.tasks.knot_phases` from the tail grasp on, in the order they run.
TIE_STEPS = (
    "grasp_tail.grasp",
    "pull_through.let_go_tail",
    "pull_through.fork",
    "pull_through.strip",
    "pull_through.unfork",
    "pull_through.take_standing",
    "tighten.pull",
)


@dataclass(frozen=True)
class StageReading:
    """The tie at the end of the last instance of one step.

    Attributes:
        step: the step's label, e.g. "pull_through.strip".
        time_s: when it ended, s of the recording's clock.
        threaded_determinant: the threading proxy (module docstring): above 1 threaded, 1 not,
            0 no bead held.
        wound_beads: beads (1..N) between the wound jaws.
        tail_depth_m: how far along the jaws from their pivot the one of them furthest along
            the thread lies (the bead the proxy reads), m (None: no bead held).
        holder_beads: beads (1..N) between the holder's jaws, open or closed (at the strip,
            the tail passing the fork's slot).
        knotted: whether the thread itself holds a knot now (`knot_check.thread_is_knotted`):
            the measure once the loops are off the jaws, where the proxy reads 0 if the wound
            jaws drop the tail.
    """

    step: str
    time_s: float
    threaded_determinant: int
    wound_beads: tuple[int, ...]
    tail_depth_m: float | None
    holder_beads: tuple[int, ...]
    knotted: bool


def read_tie_stages(
    recording: Recording,
    *,
    holder: str = "left",
    wound: str = "right",
    steps: Sequence[str] = TIE_STEPS,
) -> list[StageReading]:
    """Read the tie of a knot recording at the end of each of `steps` it performed.

    Raises:
        InputError: the recording has no step labels of a tie, or no state rows.
    """
    labels = recording.metadata.labels or {}
    ends: dict[str, float] = {}
    for step in labels.get("steps", []):
        if step["name"] in steps:
            ends[step["name"]] = float(step["end_s"])  # the last instance wins
    if not ends:
        raise InputError(f"{recording.path}: no step labels of a tie ({', '.join(steps)})")
    if recording.states is None or len(recording.states.t) == 0:
        raise InputError(f"{recording.path}: no `states` rows to restore the simulation from")
    workcell = recorded_workcell(recording)
    layout = ThreadLayout.of(workcell)
    readings = []
    for step in (s for s in steps if s in ends):
        time_s = restore_state_row(workcell, recording, ends[step])
        nodes = layout.nodes(workcell)
        wound_beads = tuple(beads_between_jaws(workcell, wound, layout))
        pivot, axis = winding_axis(workcell, wound)
        determinant, depth = 0, None
        if wound_beads:
            tail = max(wound_beads)
            determinant = int(threaded_determinant(nodes, tail, pivot, axis))
            depth = float(dot(nodes[tail] - pivot, axis))
        readings.append(
            StageReading(
                step=step,
                time_s=time_s,
                threaded_determinant=determinant,
                wound_beads=wound_beads,
                tail_depth_m=depth,
                holder_beads=tuple(beads_between_jaws(workcell, holder, layout)),
                knotted=thread_is_knotted(nodes),
            )
        )
    return readings

"""The headless scripted session: the main job until the browser UI exists.

The left instrument reaches the thread near its free end, grasps it, lifts it and carries it
toward the centre of the pad, then lets go; the right instrument holds its home pose. It is the
`grasp_lift` phase list played by the scripted operator of `workcell.tasks` through simulated
Phantom devices (with tremor), and the whole run is recorded with its phase labels.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

from workcell.model import ARMS
from workcell.phantom import PhantomDevice, ScriptedSource, Tremor
from workcell.session import TeleopSession
from workcell.session_recording import open_session_recording
from workcell.tasks import primitives as p
from workcell.tasks.operator import Phase, ScriptedOperator
from workcell.tasks.variation import Variation
from workcell.teleop import TeleopSettings
from workcell.workcell import Workcell

GRASP_BEAD = 70  # bead near the free end (bead 80 is the end)
CARRY_TO = (-0.02, -0.005)  # m, where the thread is carried, nominal task frame
SETTLE_S = 0.3  # s recorded after the last phase


@dataclass(frozen=True)
class SessionResult:
    path: Path
    duration_s: float
    wall_s: float
    events: dict[str, int]
    lifted_m: float  # how high the grasped bead rose above its start, metres


def grasp_lift_phases() -> list[tuple[str, Phase]]:
    """The session's primitives, in order."""
    return [
        ("grasp", p.grasp("left", GRASP_BEAD)),
        ("lift", p.lift("left", height=0.012)),
        ("carry", p.carry("left", CARRY_TO, 0.02)),
        ("release", p.release("left")),
    ]


def run_headless_session(
    out_dir: str | Path,
    *,
    seed: int = 0,
    tremor_m: float = 0.0002,
    operator: str = "scripted",
    duration_s: float | None = None,
) -> SessionResult:
    """Run and record the scripted grasp-and-lift session; returns where it was written.

    `seed` varies the via points, pauses and tremor; `duration_s` records exactly that many
    seconds (the operator holds still once done), else until the script ends.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    path = out / f"grasp_lift_seed{seed}_{stamp}.mcap"
    wall0 = time.perf_counter()
    workcell = Workcell()
    variation = replace(Variation.none(seed), tremor_m=tremor_m)
    settings = TeleopSettings()
    script = ScriptedOperator(workcell, grasp_lift_phases(), variation, settings)
    devices = {
        arm: PhantomDevice(
            ScriptedSource(script.source(arm)),
            tremor=Tremor(tremor_m, seed=seed * 2 + k) if tremor_m > 0 else None,
        )
        for k, arm in enumerate(ARMS)
    }
    session = TeleopSession(workcell, devices, settings=settings)
    bead = script.ctx.layout.bead_bodies[GRASP_BEAD - 1]
    start_z = peak_z = float(workcell.data.xpos[bead][2])
    with open_session_recording(
        path,
        session,
        task="grasp_lift",
        operator=operator,
        seed=seed,
        settings={"tremor_m": tremor_m, "script": "workcell.headless.grasp_lift_phases"},
    ) as writer:
        settle = 0
        ticks = None if duration_s is None else round(duration_s * 1000)
        while (settle < SETTLE_S * 1000) if ticks is None else (session.tick_index < ticks):
            session.tick()
            settle += script.done
            peak_z = max(peak_z, float(workcell.data.xpos[bead][2]))
        writer.update_metadata(
            labels={
                "skill": "grasp_lift",
                "phases": [label.to_dict() for label in script.labels],
                "events": session.events_summary(),
            }
        )
    return SessionResult(
        path,
        workcell.time,
        time.perf_counter() - wall0,
        session.events_summary(),
        peak_z - start_z,
    )

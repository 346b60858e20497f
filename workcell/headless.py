"""The headless scripted session: the main job until the browser UI exists.

The left instrument reaches the thread near its free end, grasps it, lifts it and draws it
toward the centre of the pad, then releases it; the right instrument holds its home pose. Both
go through simulated Phantom devices (with tremor), and the whole run is recorded.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import mujoco
import numpy as np

from workcell.model import ARMS
from workcell.phantom import PhantomDevice, ScriptedSource, Tremor
from workcell.scripted import JAWS_DOWN_WXYZ, ScriptedOperator, TipPath, Waypoint
from workcell.session import TeleopSession
from workcell.session_recording import open_session_recording
from workcell.teleop import TeleopSettings
from workcell.workcell import Workcell

GRASP_BEAD = 70  # bead near the free end (bead 80 is the end)
GRASP_HEIGHT = 0.0012  # m, tip site above the bead centre when the jaws close


@dataclass(frozen=True)
class SessionResult:
    path: Path
    duration_s: float
    wall_s: float
    events: dict[str, int]
    lifted_m: float  # how high the grasped bead ended up above its start, metres


def grasp_and_lift_paths(workcell: Workcell, *, rng: np.random.Generator) -> dict[str, TipPath]:
    """Tip paths for both arms; small random offsets make every seed a little different."""
    bead = mujoco.mj_name2id(
        workcell.model, mujoco.mjtObj.mjOBJ_BODY, f"thread/bead{GRASP_BEAD}_link"
    )
    target = workcell.data.xpos[bead].copy()
    home_pos, home_quat = workcell.tip_pose("left")
    down = tuple(JAWS_DOWN_WXYZ)
    jitter = rng.uniform(-0.002, 0.002, size=3) * [1, 1, 0]
    above = target + [0, 0, 0.012] + jitter
    grasp = target + [0, 0, GRASP_HEIGHT]
    lifted = target + [0.004, 0, 0.015]
    drawn = np.array([-0.02, -0.005, 0.02]) + jitter
    left = TipPath(
        [
            Waypoint(0.0, tuple(home_pos), tuple(home_quat)),
            Waypoint(1.2, tuple(above), down),
            Waypoint(1.8, tuple(grasp), down),
            Waypoint(2.1, tuple(grasp), down, grip_closed=True),  # the jaws close from here
            Waypoint(2.5, tuple(grasp), down, grip_closed=True),  # ... until about here
            Waypoint(3.2, tuple(lifted), down, grip_closed=True),
            Waypoint(4.6, tuple(drawn), down, grip_closed=True),
            Waypoint(5.1, tuple(drawn), down),  # release
            Waypoint(5.8, tuple(drawn + [0, 0, 0.015]), down),
        ]
    )
    right_pos, right_quat = workcell.tip_pose("right")
    right = TipPath([Waypoint(0.0, tuple(right_pos), tuple(right_quat))])
    return {"left": left, "right": right}


def run_headless_session(
    out_dir: str | Path,
    *,
    seed: int = 0,
    tremor_m: float = 0.0002,
    operator: str = "scripted",
    duration_s: float | None = None,
) -> SessionResult:
    """Run and record the scripted grasp-and-lift session; returns where it was written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    path = out / f"grasp_lift_seed{seed}_{stamp}.mcap"
    workcell = Workcell()
    rng = np.random.default_rng(seed)
    settings = TeleopSettings()
    paths = grasp_and_lift_paths(workcell, rng=rng)
    devices = {
        arm: PhantomDevice(
            ScriptedSource(ScriptedOperator(paths[arm], settings)),
            tremor=Tremor(tremor_m, seed=seed * 2 + k) if tremor_m > 0 else None,
        )
        for k, arm in enumerate(ARMS)
    }
    session = TeleopSession(workcell, devices, settings=settings)
    duration = duration_s if duration_s is not None else paths["left"].end_time + 0.4
    bead = mujoco.mj_name2id(
        workcell.model, mujoco.mjtObj.mjOBJ_BODY, f"thread/bead{GRASP_BEAD}_link"
    )
    start_z = float(workcell.data.xpos[bead][2])
    peak_z = start_z
    wall0 = datetime.now(UTC)
    with open_session_recording(
        path,
        session,
        task="grasp_lift",
        operator=operator,
        seed=seed,
        settings={"tremor_m": tremor_m, "script": "workcell.headless.grasp_and_lift_paths"},
    ) as writer:
        for _ in range(int(round(duration * 1000))):
            session.tick()
            peak_z = max(peak_z, float(workcell.data.xpos[bead][2]))
        writer.update_metadata(labels={"events": session.events_summary()})
    wall = (datetime.now(UTC) - wall0).total_seconds()
    return SessionResult(path, duration, wall, session.events_summary(), peak_z - start_z)

"""The simulated workcell: physics at 1 kHz, instrument targets in, sensor readings out."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from workcell.exact import dot, norm
from workcell.exceptions import InputError
from workcell.kinematics import IkResult, InstrumentGeometry, inverse
from workcell.model import ARMS, ArmIndices, arm_indices, default_scene_path, load_model
from workcell.thread_layout import ThreadPose, apply_pose

PHYSICS_HZ = 1000.0  # physics steps per second (model timestep 1 ms)
FORCE_HZ = 750.0  # strain-gauge sampling rate, as on the real system
JAW_SPEED = 2.2  # rad/s per jaw, about 22 mm/s at the jaw tips: faster jaws pass through the thread
JAW_OPEN = 0.30  # rad per jaw, the open command
JAW_SQUEEZE = -0.15  # rad per jaw, the closed command: below the stop, so the jaws squeeze
CONTROLLER_WIDTH_PER_ARM = 11  # jaw target, grip flag, 6 joint targets, 3 held force
WORKCELL_CONTROLLER_WIDTH = 2 * CONTROLLER_WIDTH_PER_ARM + 1  # `controller_state()`: both arms,
#   then the force sample counter


@dataclass
class _ArmController:
    """What the runtime remembers per arm between steps (part of every snapshot)."""

    jaw_target: float
    grip_closed: bool
    joint_targets: np.ndarray  # (6,)
    held_force: np.ndarray  # (3,) N, instrument frame, last 750 Hz sample

    def to_vector(self) -> np.ndarray:
        return np.concatenate(
            [[self.jaw_target, float(self.grip_closed)], self.joint_targets, self.held_force]
        )

    @classmethod
    def from_vector(cls, v: np.ndarray) -> _ArmController:
        return cls(float(v[0]), bool(v[1] > 0.5), v[2:8].copy(), v[8:11].copy())


def quat_to_mat(quat_wxyz: npt.ArrayLike) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion (w, x, y, z); the quaternion is normalized first."""
    q = np.asarray(quat_wxyz, dtype=float)
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, q / norm(q))
    return mat.reshape(3, 3)


def mat_to_quat(mat: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with w >= 0 of a (3, 3) rotation."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat, dtype=float).reshape(9))
    return quat if quat[0] >= 0 else -quat


class Workcell:
    """The MuJoCo scene with its two instruments, stepped at 1 kHz.

    Targets are tip poses per arm (`set_target`); closed-form inverse kinematics turns them into
    joint servo targets, clamped at the joint limits (reported in the returned `IkResult`).
    Readings: tip pose, shaft force (sampled at 750 Hz), jaw opening and tip-to-tissue distance.
    After `step`, readings describe the state at the start of the last step (time - 1 ms), as
    MuJoCo evaluates them before integrating; sessions stamp them with that time.
    """

    def __init__(
        self, scene_path: str | Path | None = None, *, model: mujoco.MjModel | None = None
    ) -> None:
        self.scene_path = Path(scene_path) if scene_path is not None else default_scene_path()
        self.model = model if model is not None else load_model(self.scene_path)
        self.data = mujoco.MjData(self.model)
        self.arms: dict[str, ArmIndices] = {a: arm_indices(self.model, a) for a in ARMS}
        self._shaft_body = {
            a: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"{a}/shaft_link")
            for a in ARMS
        }
        self._home_key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")
        self._controllers: dict[str, _ArmController] = {}
        self._force_sample = -1
        self.thread_pose: ThreadPose | None = None
        self.reset()
        self.geometry = {a: self._read_geometry(a) for a in ARMS}

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the `home` keyframe: instruments at home, jaws open, thread at rest."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._home_key)
        if self.thread_pose is not None:
            apply_pose(self.model, self.data, self.thread_pose)
        mujoco.mj_forward(self.model, self.data)
        for arm, ix in self.arms.items():
            self._controllers[arm] = _ArmController(
                jaw_target=float(self.data.ctrl[ix.grip_actuator]),
                grip_closed=False,
                joint_targets=self.data.ctrl[ix.actuators].copy(),
                held_force=np.zeros(3),
            )
        self._force_sample = -1
        self._sample_force(0.0)

    def lay_thread(self, pose: ThreadPose) -> None:
        """Stitch the thread at another point of the pad and reset with it laid out from there.

        This changes the model (the stitch position), which forks share: call it on a workcell
        of your own, before forking. Sessions record the pose so replays apply it too.
        """
        self.thread_pose = pose
        self.reset()

    @property
    def time(self) -> float:
        """Simulated time, seconds."""
        return float(self.data.time)

    @property
    def state_size(self) -> int:
        return int(mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION))

    def get_state(self) -> np.ndarray:
        """MuJoCo's full integration state (time, qpos, qvel, act, ctrl, warmstart, ...)."""
        state = np.empty(self.state_size)
        mujoco.mj_getState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        return state

    def controller_state(self) -> np.ndarray:
        """The runtime's own state beside MuJoCo's: jaw ramps, joint targets, held forces."""
        parts = [self._controllers[a].to_vector() for a in ARMS]
        return np.concatenate([*parts, [float(self._force_sample)]])

    def set_state(self, state: np.ndarray, controller: np.ndarray) -> None:
        """Restore a snapshot taken with `get_state` and `controller_state`."""
        state = np.asarray(state, dtype=float)
        if state.shape != (self.state_size,):
            raise InputError(f"state has shape {state.shape}, expected ({self.state_size},)")
        width = CONTROLLER_WIDTH_PER_ARM
        if np.shape(controller) != (WORKCELL_CONTROLLER_WIDTH,):
            raise InputError(
                f"controller state has shape {np.shape(controller)}, "
                f"expected ({WORKCELL_CONTROLLER_WIDTH},)"
            )
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.model, self.data)
        for k, arm in enumerate(ARMS):
            self._controllers[arm] = _ArmController.from_vector(
                np.asarray(controller[k * width : (k + 1) * width], dtype=float)
            )
        self._force_sample = int(controller[-1])

    def fork(self) -> Workcell:
        """An independent copy of the whole simulation; stepping it leaves this one untouched."""
        twin = Workcell.__new__(Workcell)
        twin.scene_path = self.scene_path
        twin.model = self.model  # read-only during stepping, safe to share
        twin.data = mujoco.MjData(self.model)
        mujoco.mj_copyData(twin.data, self.model, self.data)
        twin.arms = self.arms
        twin._shaft_body = self._shaft_body
        twin._home_key = self._home_key
        twin.geometry = self.geometry
        twin._controllers = {
            a: _ArmController.from_vector(c.to_vector()) for a, c in self._controllers.items()
        }
        twin._force_sample = self._force_sample
        twin.thread_pose = self.thread_pose
        return twin

    # -- commands ----------------------------------------------------------------------------
    def set_target(
        self, arm: str, tip_pos: npt.ArrayLike, tip_quat: npt.ArrayLike, *, grip_closed: bool
    ) -> IkResult:
        """Servo `arm`'s tip toward a pose: position (3,) metres, world-from-tip quaternion wxyz.

        Raises:
            InputError: unknown arm, wrong shape, or a non-finite value (nothing is changed).
        """
        if arm not in self.arms:
            raise InputError(f"unknown arm '{arm}', expected one of {ARMS}")
        pos = np.asarray(tip_pos, dtype=float)
        quat = np.asarray(tip_quat, dtype=float)
        if pos.shape != (3,) or quat.shape != (4,):
            raise InputError(f"{arm} target: position {pos.shape} / quaternion {quat.shape}")
        values = pos.tolist() + quat.tolist()
        if not all(map(math.isfinite, values)):
            raise InputError(f"{arm} target is not finite: position {pos}, quaternion {quat}")
        if sum(v * v for v in values[3:]) < 1e-12:
            raise InputError(f"{arm} target quaternion {quat} has zero length")
        ctrl = self._controllers[arm]
        result = inverse(
            self.geometry[arm], pos, quat_to_mat(quat), previous_roll=ctrl.joint_targets[3]
        )
        ctrl.joint_targets = result.joints
        ctrl.grip_closed = bool(grip_closed)
        self.data.ctrl[self.arms[arm].actuators] = result.joints
        return result

    def step(self, n: int = 1) -> None:
        """Advance physics by n steps of 1 ms, ramping the jaws and sampling the gauges."""
        dt = self.model.opt.timestep
        for _ in range(n):
            for arm, ix in self.arms.items():
                ctrl = self._controllers[arm]
                goal = JAW_SQUEEZE if ctrl.grip_closed else JAW_OPEN
                step = JAW_SPEED * dt
                ctrl.jaw_target += min(max(goal - ctrl.jaw_target, -step), step)
                self.data.ctrl[ix.grip_actuator] = ctrl.jaw_target
            mujoco.mj_step(self.model, self.data)
            # mj_step evaluates sensors and poses before integrating: the readings now in
            # `data` describe the state at the start of this step.
            self._sample_force(self.data.time - dt)

    # -- readings ----------------------------------------------------------------------------
    def tip_pose(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (3,) metres, world frame, and world-from-tip quaternion wxyz."""
        site = self.arms[arm].tip_site
        return self.data.site_xpos[site].copy(), mat_to_quat(self.data.site_xmat[site])

    def tip_force(self, arm: str) -> np.ndarray:
        """Force on the tip from its surroundings, (3,) newtons, instrument (shaft) frame.

        Sampled at 750 Hz and held in between; the weight of the wrist and jaws is removed.
        """
        return self._controllers[arm].held_force.copy()

    def grip_opening(self, arm: str) -> float:
        """Jaw opening, 0 closed (at the stop or on the thread) to 1 fully open."""
        ix = self.arms[arm]
        angle = float(self.data.qpos[ix.jaw_qpos])
        return float(np.clip(angle / ix.jaw_range[1], 0.0, 1.0))

    def tissue_distance(self, arm: str) -> float:
        """Distance from the lower jaw to the tissue pad, metres (0 in contact)."""
        return max(0.0, float(self.data.sensordata[self.arms[arm].distance_sensor_adr]))

    def joint_positions(self, arm: str) -> np.ndarray:
        """(6,) yaw, pitch (rad), insertion (m), roll, wrist pitch, wrist yaw (rad)."""
        return self.data.qpos[self.arms[arm].qpos].copy()

    # -- internals ---------------------------------------------------------------------------
    def _read_geometry(self, arm: str) -> InstrumentGeometry:
        ix = self.arms[arm]
        return InstrumentGeometry(
            trocar=self.data.xpos[ix.base_body].copy(),
            base_rotation=self.data.xmat[ix.base_body].reshape(3, 3).copy(),
            tip_offset=self.model.site_pos[ix.tip_site].copy(),
            joint_ranges=ix.joint_ranges.copy(),
        )

    def _sample_force(self, reading_time: float) -> None:
        index = int(np.floor(reading_time * FORCE_HZ + 1e-6))
        if index == self._force_sample:
            return
        self._force_sample = index
        for arm, ix in self.arms.items():
            self._controllers[arm].held_force = self._gauge_force(arm, ix)

    def _gauge_force(self, arm: str, ix: ArmIndices) -> np.ndarray:
        # The <force> sensor gives what the shaft exerts on the wrist subtree, in the gauge
        # site's frame. The environment's force on the tip balances it and the subtree's weight.
        raw = self.data.sensordata[ix.force_sensor_adr : ix.force_sensor_adr + 3]
        site_rot = self.data.site_xmat[ix.gauge_site].reshape(3, 3)
        weight = self.model.body_subtreemass[ix.wrist_body] * self.model.opt.gravity
        external_world = -dot(site_rot, raw) - weight
        shaft_rot = self.data.xmat[self._shaft_body[arm]].reshape(3, 3)
        return dot(shaft_rot.T, external_world)

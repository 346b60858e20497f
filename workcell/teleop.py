"""Teleoperation mapping: Phantom stylus motion to instrument tip targets.

Motion is relative and scaled: while the clutch is released, the tip moves by `scale` times the
stylus displacement since the last clutch release (rotated from the device frame into the world
frame), and turns by the stylus rotation since then. Pressing the clutch freezes the tip so the
operator can re-centre the stylus. Targets outside the workspace box are clamped and reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workcell.exact import dot
from workcell.phantom import PhantomSample
from workcell.workcell import mat_to_quat, quat_to_mat

# Device frame (x right, y up, z toward the operator) to world frame (x right, y away, z up).
DEVICE_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
TELEOP_STATE_WIDTH = 38  # per arm, see ArmTeleop.state_vector


@dataclass(frozen=True)
class TeleopSettings:
    """How stylus motion maps to tip motion.

    scale: tip metres per stylus metre (0.4 is a 2.5:1 motion reduction).
    workspace_min, workspace_max: (3,) corners of the box, world frame, metres, that tip
        targets are clamped to (above the tissue pad).
    """

    scale: float = 0.4
    workspace_min: tuple[float, float, float] = (-0.095, -0.065, 0.0005)
    workspace_max: tuple[float, float, float] = (0.095, 0.065, 0.08)

    def to_dict(self) -> dict[str, object]:
        return {
            "scale": self.scale,
            "workspace_min": list(self.workspace_min),
            "workspace_max": list(self.workspace_max),
        }

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> TeleopSettings:
        def triple(key: str, default: tuple[float, float, float]) -> tuple[float, float, float]:
            value = data.get(key, default)
            assert isinstance(value, (list, tuple)) and len(value) == 3, key
            return (float(value[0]), float(value[1]), float(value[2]))

        scale = data.get("scale", cls.scale)
        assert isinstance(scale, (int, float)), "scale"
        return cls(
            scale=float(scale),
            workspace_min=triple("workspace_min", cls.workspace_min),
            workspace_max=triple("workspace_max", cls.workspace_max),
        )


@dataclass(frozen=True)
class TipCommand:
    """A tip target for the workcell, and whether the workspace box changed it."""

    position: np.ndarray  # (3,) m, world
    quat: np.ndarray  # (4,) wxyz, world-from-tip
    grip_closed: bool
    workspace_clamped: bool


@dataclass
class ArmTeleop:
    """The mapping for one arm; its state is part of every recording snapshot."""

    settings: TeleopSettings
    tip_position: np.ndarray  # (3,) current tip target, m
    tip_rotation: np.ndarray  # (3, 3) current tip target rotation
    grip_closed: bool = False
    _engaged: bool = field(default=False, repr=False)  # False: next sample re-anchors
    _anchor_device_pos: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    _anchor_device_rot: np.ndarray = field(default_factory=lambda: np.eye(3), repr=False)
    _anchor_tip_pos: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    _anchor_tip_rot: np.ndarray = field(default_factory=lambda: np.eye(3), repr=False)

    def update(self, sample: PhantomSample | None) -> TipCommand:
        """Map one device reading (None: no good reading yet) to a tip command."""
        clamped = False
        if sample is not None:
            self.grip_closed = sample.button
            if sample.clutch:
                self._engaged = False
            else:
                device_rot = quat_to_mat(sample.quat)
                if not self._engaged:
                    self._anchor_device_pos = sample.position.copy()
                    self._anchor_device_rot = device_rot
                    self._anchor_tip_pos = self.tip_position.copy()
                    self._anchor_tip_rot = self.tip_rotation.copy()
                    self._engaged = True
                delta = dot(DEVICE_TO_WORLD, sample.position - self._anchor_device_pos)
                wanted = self._anchor_tip_pos + self.settings.scale * delta
                lo, hi = self.settings.workspace_min, self.settings.workspace_max
                inside = [
                    min(max(w, a), b) for w, a, b in zip(wanted.tolist(), lo, hi, strict=True)
                ]
                self.tip_position = np.array(inside)
                clamped = inside != wanted.tolist()
                turn = dot(
                    dot(dot(DEVICE_TO_WORLD, device_rot), self._anchor_device_rot.T),
                    DEVICE_TO_WORLD.T,
                )
                self.tip_rotation = dot(turn, self._anchor_tip_rot)
        return TipCommand(
            self.tip_position.copy(), mat_to_quat(self.tip_rotation), self.grip_closed, clamped
        )

    def state_vector(self) -> np.ndarray:
        """(38,) everything `update` depends on besides the next sample; rotations as 3x3, so
        that a restored mapping continues bit for bit."""
        return np.concatenate(
            [
                self.tip_position,
                self.tip_rotation.reshape(9),
                [float(self.grip_closed), float(self._engaged)],
                self._anchor_device_pos,
                self._anchor_device_rot.reshape(9),
                self._anchor_tip_pos,
                self._anchor_tip_rot.reshape(9),
            ]
        )

    def set_state_vector(self, v: np.ndarray) -> None:
        v = np.asarray(v, dtype=float)
        if v.shape != (TELEOP_STATE_WIDTH,):
            raise ValueError(f"teleop state has shape {v.shape}, expected ({TELEOP_STATE_WIDTH},)")
        self.tip_position = v[0:3].copy()
        self.tip_rotation = v[3:12].reshape(3, 3).copy()
        self.grip_closed, self._engaged = bool(v[12] > 0.5), bool(v[13] > 0.5)
        self._anchor_device_pos = v[14:17].copy()
        self._anchor_device_rot = v[17:26].reshape(3, 3).copy()
        self._anchor_tip_pos = v[26:29].copy()
        self._anchor_tip_rot = v[29:38].reshape(3, 3).copy()


def device_pose_for_tip(
    settings: TeleopSettings,
    anchor_tip: tuple[np.ndarray, np.ndarray],
    tip: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """The stylus pose that commands a tip pose, for a stylus engaged at the device origin.

    Scripted operators plan tip poses in the world and drive the device with this: a stylus that
    starts at position 0 with identity rotation while the tip is at `anchor_tip`, then moves to
    the returned pose, puts the tip at `tip` (inside the workspace box).

    Args:
        settings: the teleoperation mapping.
        anchor_tip: tip (position (3,) m, rotation (3, 3)) when the stylus engaged.
        tip: wanted tip (position, rotation).

    Returns:
        Stylus position (3,) metres and rotation (3, 3), device frame.
    """
    position = dot(DEVICE_TO_WORLD.T, (np.asarray(tip[0]) - anchor_tip[0]) / settings.scale)
    turn = dot(tip[1], np.asarray(anchor_tip[1]).T)
    return position, dot(dot(DEVICE_TO_WORLD.T, turn), DEVICE_TO_WORLD)

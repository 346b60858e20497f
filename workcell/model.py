"""Loading the MJCF scene and naming its parts."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from workcell.exceptions import ModelLoadError

ARMS = ("left", "right")
ARM_JOINTS = (
    "rcm_yaw_joint",
    "rcm_pitch_joint",
    "insertion_joint",
    "roll_joint",
    "wrist_pitch_joint",
    "wrist_yaw_joint",
)
ARM_ACTUATORS = ("rcm_yaw", "rcm_pitch", "insertion", "roll", "wrist_pitch", "wrist_yaw")


def models_dir() -> Path:
    """The folder holding scene.xml: $WORKCELL_MODELS, else the repository's models/."""
    env = os.environ.get("WORKCELL_MODELS")
    return Path(env) if env else Path(__file__).resolve().parent.parent / "models"


def default_scene_path() -> Path:
    return models_dir() / "scene.xml"


def model_sha256(scene_path: Path) -> str:
    """SHA-256 over the scene file and every .xml beside it (the files it includes)."""
    digest = hashlib.sha256()
    for path in sorted(scene_path.parent.glob("*.xml")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def load_model(scene_path: str | Path | None = None) -> mujoco.MjModel:
    """Compile the scene, raising `ModelLoadError` that names the file and MuJoCo's reason."""
    path = Path(scene_path) if scene_path is not None else default_scene_path()
    if not path.is_file():
        raise ModelLoadError(f"{path}: no such model file")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:  # MuJoCo reports XML and compile errors as ValueError
        raise ModelLoadError(f"{path}: MuJoCo could not compile the model: {err}") from err
    check_model(model, path)
    return model


@dataclass(frozen=True)
class ArmIndices:
    """Where one arm's parts live in the model's arrays."""

    qpos: np.ndarray  # (6,) qpos addresses of ARM_JOINTS
    dof: np.ndarray  # (6,) dof addresses
    actuators: np.ndarray  # (6,) actuator ids of ARM_ACTUATORS
    grip_actuator: int
    jaw_qpos: int  # qpos address of the upper jaw joint
    jaw_range: tuple[float, float]  # radians, per jaw
    base_body: int
    wrist_body: int  # wrist_yaw_link: origin at the wrist point, carries the gauge
    tip_site: int
    gauge_site: int
    force_sensor_adr: int
    distance_sensor_adr: int
    joint_ranges: np.ndarray  # (6, 2)


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, path: object) -> int:
    index = mujoco.mj_name2id(model, kind, name)
    if index < 0:
        raise ModelLoadError(f"{path}: the model has no {kind.name[5:].lower()} named '{name}'")
    return int(index)


def arm_indices(model: mujoco.MjModel, arm: str, path: object = "model") -> ArmIndices:
    """Look up one arm's joints, actuators, sites and sensors by their prefixed names."""
    obj = mujoco.mjtObj
    joints = [_id(model, obj.mjOBJ_JOINT, f"{arm}/{j}", path) for j in ARM_JOINTS]
    jaw = _id(model, obj.mjOBJ_JOINT, f"{arm}/jaw_upper_joint", path)
    force = _id(model, obj.mjOBJ_SENSOR, f"{arm}/gauge_force", path)
    dist = _id(model, obj.mjOBJ_SENSOR, f"{arm}/tissue_distance", path)
    return ArmIndices(
        qpos=np.array([model.jnt_qposadr[j] for j in joints]),
        dof=np.array([model.jnt_dofadr[j] for j in joints]),
        actuators=np.array(
            [_id(model, obj.mjOBJ_ACTUATOR, f"{arm}/{a}", path) for a in ARM_ACTUATORS]
        ),
        grip_actuator=_id(model, obj.mjOBJ_ACTUATOR, f"{arm}/grip", path),
        jaw_qpos=int(model.jnt_qposadr[jaw]),
        jaw_range=(float(model.jnt_range[jaw, 0]), float(model.jnt_range[jaw, 1])),
        base_body=_id(model, obj.mjOBJ_BODY, f"{arm}/base_link", path),
        wrist_body=_id(model, obj.mjOBJ_BODY, f"{arm}/wrist_yaw_link", path),
        tip_site=_id(model, obj.mjOBJ_SITE, f"{arm}/tip_site", path),
        gauge_site=_id(model, obj.mjOBJ_SITE, f"{arm}/gauge_site", path),
        force_sensor_adr=int(model.sensor_adr[force]),
        distance_sensor_adr=int(model.sensor_adr[dist]),
        joint_ranges=np.array([model.jnt_range[j] for j in joints]),
    )


def check_model(model: mujoco.MjModel, path: object = "model") -> None:
    """Raise `ModelLoadError` unless the model has everything the runtime drives and reads."""
    for arm in ARMS:
        arm_indices(model, arm, path)
    _id(model, mujoco.mjtObj.mjOBJ_KEY, "home", path)
    if model.opt.timestep != 0.001:
        raise ModelLoadError(f"{path}: option timestep is {model.opt.timestep} s, expected 0.001")

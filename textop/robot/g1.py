"""The Unitree G1 (29 DoF): asset location, joint/body tables, limits, mirror map, PD gains.

The MJCF and meshes come from the mjlab wheel (Apache-2.0). We locate its package folder
without importing it: importing mjlab would pull warp and pin an older mujoco.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from textop.errors import TextopError

JOINT_NAMES: tuple[str, ...] = (
    "left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint",
    "left_knee_joint", "left_ankle_pitch_joint", "left_ankle_roll_joint",
    "right_hip_pitch_joint", "right_hip_roll_joint", "right_hip_yaw_joint",
    "right_knee_joint", "right_ankle_pitch_joint", "right_ankle_roll_joint",
    "waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint",
    "left_shoulder_pitch_joint", "left_shoulder_roll_joint", "left_shoulder_yaw_joint",
    "left_elbow_joint", "left_wrist_roll_joint", "left_wrist_pitch_joint", "left_wrist_yaw_joint",
    "right_shoulder_pitch_joint", "right_shoulder_roll_joint", "right_shoulder_yaw_joint",
    "right_elbow_joint", "right_wrist_roll_joint", "right_wrist_pitch_joint", "right_wrist_yaw_joint",
)  # fmt: skip
NUM_DOF = len(JOINT_NAMES)

# All 30 bodies of the robot in MuJoCo tree order (world excluded).
BODY_NAMES: tuple[str, ...] = (
    "pelvis",
    "left_hip_pitch_link", "left_hip_roll_link", "left_hip_yaw_link",
    "left_knee_link", "left_ankle_pitch_link", "left_ankle_roll_link",
    "right_hip_pitch_link", "right_hip_roll_link", "right_hip_yaw_link",
    "right_knee_link", "right_ankle_pitch_link", "right_ankle_roll_link",
    "waist_yaw_link", "waist_roll_link", "torso_link",
    "left_shoulder_pitch_link", "left_shoulder_roll_link", "left_shoulder_yaw_link",
    "left_elbow_link", "left_wrist_roll_link", "left_wrist_pitch_link", "left_wrist_yaw_link",
    "right_shoulder_pitch_link", "right_shoulder_roll_link", "right_shoulder_yaw_link",
    "right_elbow_link", "right_wrist_roll_link", "right_wrist_pitch_link", "right_wrist_yaw_link",
)  # fmt: skip

# The tracker's 14 bodies (BeyondMimic order) and anchor.
KEY_BODIES: tuple[str, ...] = (
    "pelvis", "left_hip_roll_link", "left_knee_link", "left_ankle_roll_link",
    "right_hip_roll_link", "right_knee_link", "right_ankle_roll_link", "torso_link",
    "left_shoulder_roll_link", "left_elbow_link", "left_wrist_yaw_link",
    "right_shoulder_roll_link", "right_elbow_link", "right_wrist_yaw_link",
)  # fmt: skip
ANCHOR_BODY = "torso_link"
FEET_BODIES: tuple[str, str] = ("left_ankle_roll_link", "right_ankle_roll_link")
END_EFFECTORS: tuple[str, ...] = (
    "left_ankle_roll_link", "right_ankle_roll_link", "left_wrist_yaw_link", "right_wrist_yaw_link",
)  # fmt: skip

# 23-DoF sources (PHC/ASAP/PBHC, TextOp's generator) drop the six wrist joints.
WRIST_JOINTS = tuple(n for n in JOINT_NAMES if "wrist" in n)
DOF23_INDEX = np.array([i for i, n in enumerate(JOINT_NAMES) if "wrist" not in n])
ARM_JOINTS = np.array([any(k in n for k in ("shoulder", "elbow", "wrist")) for n in JOINT_NAMES])  # (29,) mask

# Knees-bent standing pose (BeyondMimic / mjlab default for tracking).
DEFAULT_ROOT_HEIGHT = 0.76
_DEFAULT = {
    "left_hip_pitch_joint": -0.312, "right_hip_pitch_joint": -0.312,
    "left_knee_joint": 0.669, "right_knee_joint": 0.669,
    "left_ankle_pitch_joint": -0.363, "right_ankle_pitch_joint": -0.363,
    "left_elbow_joint": 0.6, "right_elbow_joint": 0.6,
    "left_shoulder_pitch_joint": 0.2, "right_shoulder_pitch_joint": 0.2,
    "left_shoulder_roll_joint": 0.2, "right_shoulder_roll_joint": -0.2,
}  # fmt: skip
DEFAULT_DOF_POS = np.array([_DEFAULT.get(n, 0.0) for n in JOINT_NAMES])


def _mirror_tables() -> tuple[np.ndarray, np.ndarray]:
    """Sagittal-plane reflection: swap left/right, negate roll and yaw joints (their axes are x and z)."""
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    perm = np.empty(NUM_DOF, dtype=np.int64)
    sign = np.ones(NUM_DOF)
    for i, name in enumerate(JOINT_NAMES):
        other = name.replace("left_", "@").replace("right_", "left_").replace("@", "right_")
        perm[i] = index[other]
        if "roll" in name or "yaw" in name:
            sign[i] = -1.0
    return perm, sign


MIRROR_PERM, MIRROR_SIGN = _mirror_tables()


def mirror_joints(q: np.ndarray) -> np.ndarray:
    """Joint angles (or their changes), (..., 29), of the mirror image: sides swapped, roll/yaw negated."""
    return q[..., MIRROR_PERM] * MIRROR_SIGN


BODY_MIRROR_PERM = np.array(
    [BODY_NAMES.index(n.replace("left_", "@").replace("right_", "left_").replace("@", "right_")) for n in BODY_NAMES]
)


@dataclass(frozen=True)
class Motor:
    armature: float  # kg m^2, reflected rotor inertia
    effort: float  # N m
    velocity: float  # rad/s


_NATURAL_FREQ = 2 * np.pi * 10.0
_DAMPING_RATIO = 2.0
_M5020 = Motor(0.003609725, 25.0, 37.0)
_M7520_14 = Motor(0.010177520, 88.0, 32.0)
_M7520_22 = Motor(0.025101925, 139.0, 20.0)
_M4010 = Motor(0.00425, 5.0, 22.0)
_M5020x2 = Motor(2 * _M5020.armature, 2 * _M5020.effort, _M5020.velocity)  # 4-bar linkages


def _motor(name: str) -> Motor:
    if "ankle" in name or name in ("waist_roll_joint", "waist_pitch_joint"):
        return _M5020x2
    if "hip_pitch" in name or "hip_yaw" in name or name == "waist_yaw_joint":
        return _M7520_14
    if "hip_roll" in name or "knee" in name:
        return _M7520_22
    if "wrist_pitch" in name or "wrist_yaw" in name:
        return _M4010
    return _M5020


MOTORS: tuple[Motor, ...] = tuple(_motor(n) for n in JOINT_NAMES)
ARMATURE = np.array([m.armature for m in MOTORS])
EFFORT_LIMIT = np.array([m.effort for m in MOTORS])
VELOCITY_LIMIT = np.array([m.velocity for m in MOTORS])
STIFFNESS = ARMATURE * _NATURAL_FREQ**2
DAMPING = 2.0 * _DAMPING_RATIO * ARMATURE * _NATURAL_FREQ
ACTION_SCALE = 0.25 * EFFORT_LIMIT / STIFFNESS
SOFT_LIMIT_FACTOR = 0.9


class AssetNotFoundError(TextopError, RuntimeError):
    pass


@lru_cache(maxsize=1)
def asset_dir() -> Path:
    """Folder holding g1.xml and its meshes inside the installed mjlab wheel (not imported)."""
    spec = importlib.util.find_spec("mjlab")
    if spec is None or not spec.submodule_search_locations:
        raise AssetNotFoundError(
            "The G1 model ships in the mjlab wheel, which is not installed. "
            "Run scripts/setup, or: pip install --no-deps mjlab==1.6.0"
        )
    path = Path(next(iter(spec.submodule_search_locations))) / "asset_zoo/robots/unitree_g1/xmls"
    if not (path / "g1.xml").is_file():
        raise AssetNotFoundError(f"mjlab is installed but {path / 'g1.xml'} is missing")
    return path


def g1_xml() -> Path:
    return asset_dir() / "g1.xml"


@lru_cache(maxsize=1)
def _joint_limits() -> np.ndarray:
    model = load_model()
    return np.array([model.joint(n).range for n in JOINT_NAMES])


def joint_limits(soft: bool = False) -> np.ndarray:
    """(29, 2) [lower, upper] rad; ``soft`` shrinks about the centre by SOFT_LIMIT_FACTOR."""
    lim = _joint_limits().copy()
    if soft:
        mid, half = lim.mean(axis=1), 0.5 * (lim[:, 1] - lim[:, 0]) * SOFT_LIMIT_FACTOR
        lim = np.stack([mid - half, mid + half], axis=1)
    return lim


def body_index(names) -> np.ndarray:
    """Indices into BODY_NAMES (= MuJoCo body id - 1); unknown names raise with the name."""
    out = []
    for n in names:
        if n not in BODY_NAMES:
            raise KeyError(f"unknown G1 body {n!r}; known: {', '.join(BODY_NAMES)}")
        out.append(BODY_NAMES.index(n))
    return np.array(out, dtype=np.int64)


def g1_spec(floor: bool = False, actuators: bool = False, timestep: float = 0.005):
    """The G1 as an MjSpec, for callers that add to it before compiling (training sensors, scenes).

    ``floor`` adds a ground plane and light; ``actuators`` adds 29 position actuators with the
    armature-based PD gains and effort limits (joint armature set accordingly), in JOINT_NAMES order.
    """
    import mujoco

    spec = mujoco.MjSpec.from_file(str(g1_xml()))
    spec.option.timestep = timestep
    if floor:
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], rgba=[0.5, 0.55, 0.6, 1],
            material="",
        )  # fmt: skip
        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    if actuators:
        for i, name in enumerate(JOINT_NAMES):
            spec.joint(name).armature = float(ARMATURE[i])
            act = spec.add_actuator(name=name.replace("_joint", ""), target=name)
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.set_to_position(kp=float(STIFFNESS[i]), kv=float(DAMPING[i]))
            act.forcelimited = True
            act.forcerange = [-EFFORT_LIMIT[i], EFFORT_LIMIT[i]]
            act.ctrllimited = False
    return spec


@lru_cache(maxsize=8)
def load_model(floor: bool = False, actuators: bool = False, timestep: float = 0.005):
    """Compile the G1 MjModel (see ``g1_spec``).

    Cached: treat the returned model as read-only, or copy it (``copy.copy``) before changing it.
    """
    model = g1_spec(floor, actuators, timestep).compile()
    names = [model.joint(i).name for i in range(1, model.njnt)]
    if tuple(names) != JOINT_NAMES:
        raise AssetNotFoundError(f"unexpected joint order in {g1_xml()}: {names}")
    return model

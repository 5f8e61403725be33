"""The Unitree G1: model, tables, gains, mirror map and forward kinematics."""

from textop.robot.g1 import (  # noqa: F401
    ACTION_SCALE, ANCHOR_BODY, ARMATURE, BODY_MIRROR_PERM, BODY_NAMES, DAMPING, DEFAULT_DOF_POS,
    DEFAULT_ROOT_HEIGHT, DOF23_INDEX, EFFORT_LIMIT, END_EFFECTORS, FEET_BODIES, JOINT_NAMES, KEY_BODIES,
    MIRROR_PERM, MIRROR_SIGN, NUM_DOF, STIFFNESS, VELOCITY_LIMIT, WRIST_JOINTS, AssetNotFoundError,
    asset_dir, body_index, g1_xml, joint_limits, load_model,
)  # fmt: skip
from textop.robot.kinematics import TorchFK, fk_mujoco  # noqa: F401

"""Reward and termination terms: one small pure function per row of the paper's tables.

The observation rows are the deploy layer's (textop.control.observations, re-exported here): training and the
robot build the actor input with the same functions.

Every term takes batched numpy arrays (N envs) of the robot state and the reference and returns
(N, dim) observations, (N,) rewards or (N,) booleans. Frames: "base" is the robot anchor body
(pelvis by default) — positions/orientations are expressed in it; world-frame velocities stay global.
"""

from __future__ import annotations

import numpy as np

from textop.control.observations import (  # noqa: F401  (the observation rows live in the deploy layer)
    GRAVITY_DIR,
    obs_base_ang_vel,
    obs_base_lin_vel,
    obs_key_body_ori_b,
    obs_key_body_pos_b,
    obs_projected_gravity,
    obs_ref_anchor_ori_b,
    obs_ref_anchor_pos_b,
)
from textop.geometry import quat_angle, quat_conj, quat_mul, quat_rotate, quat_yaw, yaw_quat


def _expand(q: np.ndarray, like: np.ndarray) -> np.ndarray:
    return q.reshape((q.shape[0],) + (1,) * (like.ndim - 2) + (q.shape[-1],))


# ---------------------------------------------------------------------------------------------------
# Relative body targets (BeyondMimic): the reference's body layout moved onto the robot's heading.
# ---------------------------------------------------------------------------------------------------
def relative_body_targets(robot_anchor_pos, robot_anchor_quat, ref_anchor_pos, ref_anchor_quat, ref_body_pos,
                          ref_body_quat):  # fmt: skip
    """Targets (N,B,3), (N,B,4): reference bodies rotated by the yaw offset anchor_robot * anchor_ref^-1,
    placed at [robot anchor xy, reference anchor z]."""
    delta = yaw_quat(quat_yaw(quat_mul(robot_anchor_quat, quat_conj(ref_anchor_quat))))
    origin = np.concatenate([robot_anchor_pos[:, :2], ref_anchor_pos[:, 2:3]], axis=-1)
    pos = origin[:, None, :] + quat_rotate(delta[:, None, :], ref_body_pos - ref_anchor_pos[:, None, :])
    quat = quat_mul(np.broadcast_to(delta[:, None, :], ref_body_quat.shape), ref_body_quat)
    return pos, quat


# ---------------------------------------------------------------------------------------------------
# Rewards (each returns the un-weighted per-env value; the env multiplies by weight [x dt])
# ---------------------------------------------------------------------------------------------------
def _exp(err_sq, sigma):
    return np.exp(-err_sq / sigma**2)


def rew_pelvis_pos(robot_anchor_pos, ref_anchor_pos, sigma) -> np.ndarray:
    """Global pelvis position error."""
    return _exp(np.sum((ref_anchor_pos - robot_anchor_pos) ** 2, axis=-1), sigma)


def rew_pelvis_ori(robot_anchor_quat, ref_anchor_quat, sigma) -> np.ndarray:
    """Global pelvis orientation error (geodesic angle)."""
    return _exp(quat_angle(robot_anchor_quat, ref_anchor_quat) ** 2, sigma)


def rew_body_pos(body_pos, target_pos, sigma) -> np.ndarray:
    """Mean squared key-body position error against the relative targets."""
    return _exp(np.mean(np.sum((target_pos - body_pos) ** 2, axis=-1), axis=-1), sigma)


def rew_body_ori(body_quat, target_quat, sigma) -> np.ndarray:
    return _exp(np.mean(quat_angle(body_quat, target_quat) ** 2, axis=-1), sigma)


def rew_body_lin_vel(body_lin_vel, ref_body_lin_vel, sigma) -> np.ndarray:
    return _exp(np.mean(np.sum((ref_body_lin_vel - body_lin_vel) ** 2, axis=-1), axis=-1), sigma)


def rew_body_ang_vel(body_ang_vel, ref_body_ang_vel, sigma) -> np.ndarray:
    return _exp(np.mean(np.sum((ref_body_ang_vel - body_ang_vel) ** 2, axis=-1), axis=-1), sigma)


def rew_action_rate(action, last_action) -> np.ndarray:
    return np.sum((action - last_action) ** 2, axis=-1)


def rew_joint_limit(dof_pos, soft_limits) -> np.ndarray:
    """Summed violation (rad) of the soft joint limits (29,2)."""
    return np.sum(np.clip(soft_limits[:, 0] - dof_pos, 0, None) + np.clip(dof_pos - soft_limits[:, 1], 0, None), -1)


def rew_undesired_contact(body_contact_force, threshold) -> np.ndarray:
    """Number of non-end-effector bodies in contact."""
    return np.sum(body_contact_force > threshold, axis=-1).astype(np.float64)


def rew_feet_slide(foot_lin_vel, foot_contact) -> np.ndarray:
    """Horizontal foot speed while the foot touches something."""
    return np.sum(np.linalg.norm(foot_lin_vel[..., :2], axis=-1) * foot_contact, axis=-1)


def rew_soft_landing(foot_force, foot_contact, last_foot_contact) -> np.ndarray:
    """Contact force of feet at touchdown (in contact now, not at the previous step)."""
    return np.sum(foot_force * (foot_contact & ~last_foot_contact), axis=-1)


def rew_overspeed(dof_vel, limit) -> np.ndarray:
    """Summed joint speed above ``limit`` rad/s."""
    return np.sum(np.clip(np.abs(dof_vel) - limit, 0, None), axis=-1)


def rew_overeffort(desired_torque, effort_limit) -> np.ndarray:
    """Summed relative excess of the PD's desired torque over the actuator limit (clipped in sim)."""
    return np.sum(np.clip(np.abs(desired_torque) / effort_limit - 1.0, 0, None), axis=-1)


def pd_torque(target, dof_pos, dof_vel, kp, kd) -> np.ndarray:
    return kp * (target - dof_pos) - kd * dof_vel


# ---------------------------------------------------------------------------------------------------
# Terminations
# ---------------------------------------------------------------------------------------------------
def term_pelvis_ori(robot_anchor_quat, ref_anchor_quat, threshold) -> np.ndarray:
    """|g_z| difference of the gravity direction seen from the reference vs robot pelvis."""
    g_ref = obs_projected_gravity(ref_anchor_quat)[:, 2]
    g_rob = obs_projected_gravity(robot_anchor_quat)[:, 2]
    return np.abs(g_ref - g_rob) > threshold


def term_pelvis_height(robot_anchor_pos, ref_anchor_pos, threshold) -> np.ndarray:
    return np.abs(ref_anchor_pos[:, 2] - robot_anchor_pos[:, 2]) > threshold


def term_ee_height(ee_pos, ref_ee_pos, threshold) -> np.ndarray:
    """Any end-effector's height off its (relative) target by more than ``threshold``; the target
    height equals the reference height since relative targets only move xy and yaw."""
    return np.any(np.abs(ref_ee_pos[..., 2] - ee_pos[..., 2]) > threshold, axis=-1)

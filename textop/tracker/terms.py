"""Observation, reward and termination terms: one small pure function per row of the paper's tables.

Every term takes batched numpy arrays (N envs) of the robot state and the reference and returns
(N, dim) observations, (N,) rewards or (N,) booleans. Frames: "base" is the robot anchor body
(pelvis by default) — positions/orientations are expressed in it; world-frame velocities stay global.
"""

from __future__ import annotations

import numpy as np

from textop.geometry import (
    matrix_to_6d,
    quat_angle,
    quat_conj,
    quat_mul,
    quat_rotate,
    quat_rotate_inverse,
    quat_to_matrix,
    quat_yaw,
    yaw_quat,
)  # fmt: skip

GRAVITY_DIR = np.array([0.0, 0.0, -1.0])


def _rel_6d(base_quat: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """6D (first two matrix columns) of R_base^T R, for quat (N,...,4) against base (N,4)."""
    rb = quat_to_matrix(base_quat)
    r = quat_to_matrix(quat)
    shape = (rb.shape[0],) + (1,) * (r.ndim - 3) + (3, 3)
    rel = np.swapaxes(rb.reshape(shape), -1, -2) @ r
    return matrix_to_6d(rel)


def _expand(q: np.ndarray, like: np.ndarray) -> np.ndarray:
    return q.reshape((q.shape[0],) + (1,) * (like.ndim - 2) + (q.shape[-1],))


# ---------------------------------------------------------------------------------------------------
# Observations (actor: 431; critic adds 126)
# ---------------------------------------------------------------------------------------------------
def obs_ref_anchor_pos_b(base_pos, base_quat, ref_anchor_pos) -> np.ndarray:
    """Reference pelvis positions (N,K,3) in the robot base frame -> (N, 3K)."""
    rel = quat_rotate_inverse(base_quat[:, None, :], ref_anchor_pos - base_pos[:, None, :])
    return rel.reshape(rel.shape[0], -1)


def obs_ref_anchor_ori_b(base_quat, ref_anchor_quat) -> np.ndarray:
    """Reference pelvis orientations (N,K,4) in the robot base frame, 6D -> (N, 6K)."""
    rel = _rel_6d(base_quat, ref_anchor_quat)
    return rel.reshape(rel.shape[0], -1)


def obs_projected_gravity(root_quat) -> np.ndarray:
    return quat_rotate_inverse(root_quat, np.broadcast_to(GRAVITY_DIR, root_quat[:, 1:].shape))


def obs_base_lin_vel(root_quat, root_lin_vel_w) -> np.ndarray:
    """Pelvis linear velocity in the pelvis frame (3)."""
    return quat_rotate_inverse(root_quat, root_lin_vel_w)


def obs_base_ang_vel(root_quat, root_ang_vel_w) -> np.ndarray:
    """Pelvis angular velocity in the pelvis frame (3)."""
    return quat_rotate_inverse(root_quat, root_ang_vel_w)


def obs_key_body_pos_b(base_pos, base_quat, body_pos) -> np.ndarray:
    """Robot key-body positions (N,B,3) in the base frame -> (N, 3B) (privileged)."""
    rel = quat_rotate_inverse(base_quat[:, None, :], body_pos - base_pos[:, None, :])
    return rel.reshape(rel.shape[0], -1)


def obs_key_body_ori_b(base_quat, body_quat) -> np.ndarray:
    """Robot key-body orientations (N,B,4) in the base frame, 6D -> (N, 6B) (privileged)."""
    rel = _rel_6d(base_quat, body_quat)
    return rel.reshape(rel.shape[0], -1)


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

"""The tracker's reward, declared once as data: each row names a term of the paper's table and the pure
function (textop.tracker.terms) that computes its un-weighted value from the step's inputs. The weights and
sigmas are RewardConfig fields named after the row (``<name>`` and ``<name>_sigma``); the env sums
weight x value over the rows, the config lists the rows' names, and TensorBoard logs each row.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from textop.tracker import terms as T


@dataclass(frozen=True)
class RewardInputs:
    """One step of N robots after the physics moved them, against reference frame t+1."""

    anchor_pos: np.ndarray  # (N,3) robot anchor body
    anchor_quat: np.ndarray  # (N,4)
    ref_anchor_pos: np.ndarray  # (N,3)
    ref_anchor_quat: np.ndarray  # (N,4)
    body_pos: np.ndarray  # (N,B,3) key bodies
    body_quat: np.ndarray  # (N,B,4)
    target_pos: np.ndarray  # (N,B,3) the reference's key bodies moved onto the robot (relative targets)
    target_quat: np.ndarray  # (N,B,4)
    body_lin_vel: np.ndarray  # (N,B,3)
    ref_body_lin_vel: np.ndarray  # (N,B,3)
    body_ang_vel: np.ndarray  # (N,B,3)
    ref_body_ang_vel: np.ndarray  # (N,B,3)
    action: np.ndarray  # (N,29)
    last_action: np.ndarray  # (N,29)
    dof_pos: np.ndarray  # (N,29)
    dof_vel: np.ndarray  # (N,29)
    soft_limits: np.ndarray  # (29,2)
    body_contact_force: np.ndarray  # (N,nbody) bodies that must not touch
    foot_lin_vel: np.ndarray  # (N,2,3)
    foot_force: np.ndarray  # (N,2)
    foot_contact: np.ndarray  # (N,2) bool
    last_foot_contact: np.ndarray  # (N,2) bool
    torque: np.ndarray  # (N,29) the PD's desired torque
    effort_limit: np.ndarray  # (29,)


@dataclass(frozen=True)
class RewardTerm:
    name: str
    fn: Callable[[RewardInputs, object], np.ndarray]  # (inputs, RewardConfig) -> (N,)


REWARD_TABLE: tuple[RewardTerm, ...] = (
    RewardTerm("pelvis_pos", lambda x, c: T.rew_pelvis_pos(x.anchor_pos, x.ref_anchor_pos, c.pelvis_pos_sigma)),
    RewardTerm("pelvis_ori", lambda x, c: T.rew_pelvis_ori(x.anchor_quat, x.ref_anchor_quat, c.pelvis_ori_sigma)),
    RewardTerm("body_pos", lambda x, c: T.rew_body_pos(x.body_pos, x.target_pos, c.body_pos_sigma)),
    RewardTerm("body_ori", lambda x, c: T.rew_body_ori(x.body_quat, x.target_quat, c.body_ori_sigma)),
    RewardTerm("body_lin_vel",
               lambda x, c: T.rew_body_lin_vel(x.body_lin_vel, x.ref_body_lin_vel, c.body_lin_vel_sigma)),
    RewardTerm("body_ang_vel",
               lambda x, c: T.rew_body_ang_vel(x.body_ang_vel, x.ref_body_ang_vel, c.body_ang_vel_sigma)),
    RewardTerm("action_rate", lambda x, c: T.rew_action_rate(x.action, x.last_action)),
    RewardTerm("joint_limit", lambda x, c: T.rew_joint_limit(x.dof_pos, x.soft_limits)),
    RewardTerm("undesired_contact", lambda x, c: T.rew_undesired_contact(x.body_contact_force, c.contact_threshold)),
    RewardTerm("feet_slide", lambda x, c: T.rew_feet_slide(x.foot_lin_vel, x.foot_contact)),
    RewardTerm("soft_landing", lambda x, c: T.rew_soft_landing(x.foot_force, x.foot_contact, x.last_foot_contact)),
    RewardTerm("overspeed", lambda x, c: T.rew_overspeed(x.dof_vel, c.overspeed_limit)),
    RewardTerm("overeffort", lambda x, c: T.rew_overeffort(x.torque, x.effort_limit)),
)  # fmt: skip

REWARD_TERMS: tuple[str, ...] = tuple(t.name for t in REWARD_TABLE)


def reward_terms(inputs: RewardInputs, cfg) -> dict[str, np.ndarray]:
    """Un-weighted value of every row."""
    return {t.name: t.fn(inputs, cfg) for t in REWARD_TABLE}

"""The tracker's observation, declared once as data: each row names a term, its width (per reference frame,
per key body, or fixed), the pure function that computes it and the ObsConfig field that sets its training noise.
The training env (textop.tracker.env), the deploy-side runner (textop.control.tracker_policy), the export
metadata and ``obs_layout`` all read this table, so training and the robot cannot disagree on the layout or
the arithmetic. numpy only: the deploy path imports it.

Frames: "base" is the robot anchor body (pelvis by default); positions/orientations are expressed in it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from textop.geometry import matrix_to_6d, quat_rotate_inverse, quat_to_matrix
from textop.robot import KEY_BODIES, NUM_DOF

GRAVITY_DIR = np.array([0.0, 0.0, -1.0])


def _rel_6d(base_quat: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """6D (first two matrix columns) of R_base^T R, for quat (N,...,4) against base (N,4)."""
    rb = quat_to_matrix(base_quat)
    r = quat_to_matrix(quat)
    shape = (rb.shape[0],) + (1,) * (r.ndim - 3) + (3, 3)
    rel = np.swapaxes(rb.reshape(shape), -1, -2) @ r
    return matrix_to_6d(rel)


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


@dataclass(frozen=True)
class ObsInputs:
    """Batched (N robots) state and reference a term may read; frames t..t+K-1 of the reference."""

    ref_dof_pos: np.ndarray  # (N,K,29)
    ref_dof_vel: np.ndarray  # (N,K,29)
    ref_anchor_pos: np.ndarray  # (N,K,3) world
    ref_anchor_quat: np.ndarray  # (N,K,4)
    anchor_pos: np.ndarray  # (N,3) the robot's anchor body
    anchor_quat: np.ndarray  # (N,4)
    root_quat: np.ndarray  # (N,4) pelvis
    root_lin_vel_w: np.ndarray  # (N,3) world
    root_ang_vel_w: np.ndarray  # (N,3) world
    dof_pos: np.ndarray  # (N,29)
    dof_vel: np.ndarray  # (N,29)
    default_pos: np.ndarray  # (N,29) or (29,)
    last_action: np.ndarray  # (N,29)
    key_body_pos: np.ndarray | None = None  # (N,B,3) privileged
    key_body_quat: np.ndarray | None = None  # (N,B,4)


@dataclass(frozen=True)
class ObsTerm:
    name: str
    width: int
    per: str  # "step": width per reference frame; "body": per key body; "": fixed
    fn: Callable[[ObsInputs], np.ndarray]
    noise: str | None = None  # ObsConfig field: half-width of the uniform training noise

    def size(self, future_steps: int, num_key_bodies: int = len(KEY_BODIES)) -> int:
        return self.width * {"step": future_steps, "body": num_key_bodies, "": 1}[self.per]


def _flat(x: np.ndarray) -> np.ndarray:
    return x.reshape(x.shape[0], -1)


ACTOR_TERMS: tuple[ObsTerm, ...] = (
    ObsTerm("ref_joint_pos", NUM_DOF, "step", lambda x: _flat(x.ref_dof_pos)),
    ObsTerm("ref_joint_vel", NUM_DOF, "step", lambda x: _flat(x.ref_dof_vel)),
    ObsTerm("ref_anchor_pos_b", 3, "step", lambda x: obs_ref_anchor_pos_b(x.anchor_pos, x.anchor_quat,
                                                                             x.ref_anchor_pos), "noise_anchor_pos"),
    ObsTerm("ref_anchor_ori_b", 6, "step", lambda x: obs_ref_anchor_ori_b(x.anchor_quat, x.ref_anchor_quat),
            "noise_anchor_ori"),
    ObsTerm("projected_gravity", 3, "", lambda x: obs_projected_gravity(x.root_quat), "noise_gravity"),
    ObsTerm("base_lin_vel", 3, "", lambda x: obs_base_lin_vel(x.root_quat, x.root_lin_vel_w), "noise_lin_vel"),
    ObsTerm("base_ang_vel", 3, "", lambda x: obs_base_ang_vel(x.root_quat, x.root_ang_vel_w), "noise_ang_vel"),
    ObsTerm("joint_pos_rel", NUM_DOF, "", lambda x: x.dof_pos - x.default_pos, "noise_joint_pos"),
    ObsTerm("joint_vel", NUM_DOF, "", lambda x: x.dof_vel, "noise_joint_vel"),
    ObsTerm("last_action", NUM_DOF, "", lambda x: x.last_action),
)  # fmt: skip
PRIVILEGED_TERMS: tuple[ObsTerm, ...] = (
    ObsTerm("key_body_pos_b", 3, "body", lambda x: obs_key_body_pos_b(x.anchor_pos, x.anchor_quat, x.key_body_pos)),
    ObsTerm("key_body_ori_b", 6, "body", lambda x: obs_key_body_ori_b(x.anchor_quat, x.key_body_quat)),
)
CRITIC_TERMS = ACTOR_TERMS + PRIVILEGED_TERMS


def layout(terms, future_steps: int, num_key_bodies: int = len(KEY_BODIES)) -> tuple[tuple[str, int], ...]:
    return tuple((t.name, t.size(future_steps, num_key_bodies)) for t in terms)


def observe(terms, inputs: ObsInputs) -> np.ndarray:
    """(N, sum of the terms' sizes), in table order, no noise."""
    return np.concatenate([t.fn(inputs) for t in terms], axis=-1)


def noise_scale(terms, obs_config, future_steps: int, num_key_bodies: int = len(KEY_BODIES)) -> np.ndarray:
    """Per-dimension half-width of the uniform training noise (0 for exact terms)."""
    return np.concatenate([np.full(t.size(future_steps, num_key_bodies), getattr(obs_config, t.noise) if t.noise
                                   else 0.0) for t in terms])  # fmt: skip

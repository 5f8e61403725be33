"""The tracker's observation, declared once as data: each row names a term, its width (per reference frame,
per key body, or fixed), the pure function that computes it (textop.tracker.terms) and the ObsConfig field
that sets its training noise. The env, the deploy-side runner, the export metadata and ``obs_layout`` all read
this table, so they cannot disagree on the layout. numpy only: the deploy path imports it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from textop.robot import KEY_BODIES, NUM_DOF
from textop.tracker import terms as T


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
    ObsTerm("ref_anchor_pos_b", 3, "step", lambda x: T.obs_ref_anchor_pos_b(x.anchor_pos, x.anchor_quat,
                                                                             x.ref_anchor_pos), "noise_anchor_pos"),
    ObsTerm("ref_anchor_ori_b", 6, "step", lambda x: T.obs_ref_anchor_ori_b(x.anchor_quat, x.ref_anchor_quat),
            "noise_anchor_ori"),
    ObsTerm("projected_gravity", 3, "", lambda x: T.obs_projected_gravity(x.root_quat), "noise_gravity"),
    ObsTerm("base_lin_vel", 3, "", lambda x: T.obs_base_lin_vel(x.root_quat, x.root_lin_vel_w), "noise_lin_vel"),
    ObsTerm("base_ang_vel", 3, "", lambda x: T.obs_base_ang_vel(x.root_quat, x.root_ang_vel_w), "noise_ang_vel"),
    ObsTerm("joint_pos_rel", NUM_DOF, "", lambda x: x.dof_pos - x.default_pos, "noise_joint_pos"),
    ObsTerm("joint_vel", NUM_DOF, "", lambda x: x.dof_vel, "noise_joint_vel"),
    ObsTerm("last_action", NUM_DOF, "", lambda x: x.last_action),
)  # fmt: skip
PRIVILEGED_TERMS: tuple[ObsTerm, ...] = (
    ObsTerm("key_body_pos_b", 3, "body", lambda x: T.obs_key_body_pos_b(x.anchor_pos, x.anchor_quat, x.key_body_pos)),
    ObsTerm("key_body_ori_b", 6, "body", lambda x: T.obs_key_body_ori_b(x.anchor_quat, x.key_body_quat)),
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

"""The hybrid controller as the base of a residual tracker, batched over the env's robots (numpy).

PPO from scratch does not learn to walk on two CPU cores; the locomotion-backed controller already walks, turns
and balances, but its legs ignore the reference's leg poses. A residual tracker starts from it: the joint
targets are ``hybrid(state, reference) + residual_scale * ACTION_SCALE * action`` and the actor's output
layer starts at zero, so training begins exactly at the hybrid controller and PPO (the paper's rewards,
terminations and DR) learns only the correction.

The PPO prior runs here as ``textop.control.loco.PriorMLP`` (its ONNX weights; the hybrid export traces the
same object), one matrix product per layer for all robots instead of one ONNX call per robot; a prior that is
not a plain MLP (FastSAC) runs through its ONNX file.
"""

from __future__ import annotations

import numpy as np

from textop.control import loco
from textop.control.hybrid import MEMORY_DIM, HybridConfig, hybrid_step, initial_memory
from textop.control.loco import PriorMLP


class HybridBase:
    """``targets(env)`` -> (N, 29) the hybrid controller's joint targets for every robot of a TrackingEnv,
    with its memory (prior's last action, gait clock, smoothed velocity, frame offset) per robot."""

    def __init__(self, num_envs: int, config: HybridConfig | None = None):
        self.config = config or HybridConfig()
        session = loco.LocoPolicy(self.config.prior)
        try:
            self.prior = PriorMLP(self.config.prior)
        except ValueError:  # not a plain Gemm/ELU stack (FastSAC's normalisation layers): its ONNX file, per robot
            self.prior = session
        self.low, self.high = session.command_low, session.command_high
        self.memory = np.zeros((num_envs, MEMORY_DIM))
        self.command = np.zeros((num_envs, 3))

    def _reference(self, env, ids=slice(None)):
        lib, k = env.lib, self.config.window
        rows = lib.rows(env.clip[ids, None], env.frame[ids, None] + np.arange(k))
        return (lib.body_pos[rows, 0].astype(np.float64), lib.body_quat[rows, 0].astype(np.float64),
                lib.dof_pos[rows].astype(np.float64))  # fmt: skip

    def reset(self, env, ids: np.ndarray) -> None:
        """Fresh memory for robots ``ids`` (after the env placed them): standing, aligned with the reference."""
        q = env.sim.qpos[ids]
        ref_pos, ref_quat, _ = self._reference(env, ids)
        self.memory[ids] = initial_memory(q[:, 3:7], q[:, :3], ref_pos, ref_quat, self.config.dt)

    def targets(self, env) -> np.ndarray:
        q, v = env.sim.qpos, env.sim.qvel
        ref_pos, ref_quat, ref_dof = self._reference(env)
        targets, self.command, self.memory = hybrid_step(
            self.config, self.prior, q[:, 7:], v[:, 6:], q[:, 3:7], v[:, 3:6], q[:, :3], np.ones((len(q), 1)),
            ref_pos, ref_quat, ref_dof, self.memory, self.low, self.high,
        )  # fmt: skip
        return targets

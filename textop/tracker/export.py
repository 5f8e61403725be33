"""ONNX export of a trained tracker: one self-contained file with the observation normaliser inside.

Input ``obs`` (B, 431) in the layout of ``textop.tracker.env.obs_layout``; output ``actions`` (B, 29)
in JOINT_NAMES order; joint targets = default_joint_pos + action_scale * actions (a policy trained with
``env.arm_feedforward`` or ``env.body_feedforward`` has that term added inside the graph, so this holds
for it too). Metadata follows BeyondMimic's exporter (comma-separated strings) so a deploy side
configures itself from the file.
Unlike BeyondMimic, no motion is baked in: the runtime streams the reference.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

import numpy as np
import torch
from torch import nn

from textop.robot import ACTION_SCALE, DAMPING, DEFAULT_DOF_POS, JOINT_NAMES, KEY_BODIES, STIFFNESS


class NormalizedPolicy(nn.Module):
    """actor.mlp((obs - mean) / (std + eps)) as constants in the graph.

    Folding the normaliser into the first layer's weights is algebraically the same but, in float32,
    reorders the rounding enough (std of near-constant inputs is ~eps) to break 1e-5 parity; two
    elementwise ops on 431 numbers cost nothing, so the file keeps torch's exact arithmetic.
    """

    def __init__(self, actor, arm_feedforward: float = 0.0, body_feedforward: float = 0.0):
        super().__init__()
        self.mlp = copy.deepcopy(actor.mlp)
        norm = actor.obs_normalizer
        if isinstance(norm, nn.Identity):
            dim = self.mlp[0].in_features
            mean, denom = torch.zeros(1, dim), torch.ones(1, dim)
        else:
            mean, denom = norm._mean.detach().clone(), (norm._std + norm.eps).detach().clone()
        self.register_buffer("mean", mean.reshape(1, -1))
        self.register_buffer("denom", denom.reshape(1, -1))
        self.feedforward = bool(arm_feedforward or body_feedforward)
        if self.feedforward:  # the env's feed-forward from the observation's first block, ref_joint_pos(t)
            from textop.tracker.env import feedforward_gain

            gain = feedforward_gain(arm_feedforward, body_feedforward)
            self.register_buffer("ff_default", torch.tensor(DEFAULT_DOF_POS, dtype=torch.float32)[None])
            self.register_buffer("ff_gain", torch.tensor(gain, dtype=torch.float32)[None])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        out = self.mlp((obs - self.mean) / self.denom)
        if self.feedforward:
            out = out + (obs[:, : len(JOINT_NAMES)] - self.ff_default) * self.ff_gain
        return out


def policy_metadata(cfg, run_path: str = "") -> dict[str, str]:
    from textop.tracker.env import obs_layout

    lay = obs_layout(cfg.env.obs.future_steps, privileged_actor=cfg.env.obs.privileged_actor)

    def csv(values) -> str:
        return ",".join(f"{v:.6g}" if isinstance(v, (float, np.floating)) else str(v) for v in values)

    return {
        "format": "textop-tracker-1",
        "run_path": run_path,
        "preset": cfg.preset,
        "joint_names": csv(JOINT_NAMES),
        "joint_stiffness": csv(STIFFNESS),
        "joint_damping": csv(DAMPING),
        "default_joint_pos": csv(DEFAULT_DOF_POS),
        "action_scale": csv(ACTION_SCALE),
        "observation_names": csv(n for n, _ in lay.actor),
        "observation_dims": csv(d for _, d in lay.actor),
        "observation_dim": str(lay.actor_dim),
        "future_steps": str(cfg.env.obs.future_steps),
        "privileged": str(bool(cfg.env.obs.privileged_actor)).lower(),
        "anchor_body_name": cfg.env.obs.anchor_body,
        "body_names": csv(KEY_BODIES),
        "policy_dt": f"{cfg.env.sim.policy_dt:g}",
        "sim_dt": f"{cfg.env.sim.sim_dt:g}",
        "arm_feedforward": f"{cfg.env.arm_feedforward:g}",
        "body_feedforward": f"{cfg.env.body_feedforward:g}",
    }


def export_module(module: nn.Module, obs_dim: int, out: str | os.PathLike, metadata: dict[str, str],
                  int8: bool = False) -> Path:  # fmt: skip
    """One self-contained ONNX file; ``int8``: weights dynamically quantised (4x smaller, ~4x faster
    for the paper-size MLP on a CPU, actions within a few mrad of fp32: see bench/tracker.py)."""
    from textop.motion.motion import atomic_write
    from textop.onnx_io import stamp_metadata

    module = module.eval().cpu()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)

    def write(tmp):
        import warnings

        warnings.filterwarnings("ignore", category=DeprecationWarning, module="torch.onnx")
        torch.onnx.export(
            module, (torch.zeros(1, obs_dim),), str(tmp), input_names=["obs"], output_names=["actions"],
            dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}}, opset_version=17, dynamo=False,
        )  # fmt: skip
        if int8:
            from textop.onnx_int8 import quantize_int8

            fp32 = Path(str(tmp) + ".fp32.onnx")
            Path(tmp).rename(fp32)
            try:  # error measured on observations of the unit normal's scale
                sample = np.random.default_rng(0).standard_normal((64, obs_dim)).astype(np.float32)
                quantize_int8(fp32, tmp, feeds={"obs": sample})  # records its scheme and error in the metadata
            finally:
                fp32.unlink(missing_ok=True)
        stamp_metadata(tmp, {**metadata, "precision": "int8" if int8 else "fp32"}, keep=True)  # int8's record

    return atomic_write(out, write)


def export_onnx(run: str | os.PathLike, out: str | os.PathLike, int8: bool = False) -> Path:
    """Export the last checkpoint of a run folder (or a given .pt) to ``out``."""
    from textop.tracker.train import load_policy

    actor, cfg, state = load_policy(run)
    if cfg.env.obs.actor == "wbt":
        if int8:
            raise ValueError("--int8 is for the plain tracker; a wbt fine-tuning run exports in float32 like wbt")
        return export_wbt_run(actor, cfg, out, str(run), state.get("iter", -1), state.get("stats", {}))
    if cfg.env.base == "hybrid":
        if int8:
            raise ValueError("--int8 is for the plain tracker; a residual run exports with its prior as shipped")
        return export_residual(actor, cfg, out, str(run))
    from textop.tracker.env import obs_layout

    lay = obs_layout(cfg.env.obs.future_steps, privileged_actor=cfg.env.obs.privileged_actor)
    assert lay.actor[0][0] == "ref_joint_pos", "the feed-forward reads the observation's first block"
    module = NormalizedPolicy(actor, cfg.env.arm_feedforward, cfg.env.body_feedforward)
    return export_module(module, lay.actor_dim, out, policy_metadata(cfg, str(run)), int8=int8)


def read_metadata(path: str | os.PathLike) -> dict[str, str]:
    from textop.onnx_io import metadata

    return metadata(path)


RESIDUAL_FORMAT = "textop-residual-1"


class ResidualGraph(nn.Module):
    """A residual run's whole controller: the hybrid graph (its prior inside) + the residual actor on the
    tracker observation; targets = hybrid targets + residual_scale * ACTION_SCALE * actions."""

    def __init__(self, hybrid: nn.Module, policy: nn.Module, residual_scale: float):
        super().__init__()
        self.hybrid, self.policy = hybrid, policy
        self.register_buffer("scale", torch.tensor(residual_scale * ACTION_SCALE, dtype=torch.float64)[None])

    def forward(self, dof_pos, dof_vel, base_quat, base_ang_vel, root_pos, pos_known, ref_root_pos, ref_root_quat,
                ref_dof_pos, memory, reset, obs):  # fmt: skip
        targets, command, memory = self.hybrid(dof_pos, dof_vel, base_quat, base_ang_vel, root_pos, pos_known,
                                               ref_root_pos, ref_root_quat, ref_dof_pos, memory, reset)  # fmt: skip
        actions = self.policy(obs)
        return targets + self.scale * actions.double(), command, memory, actions


def export_residual(actor, cfg, out: str | os.PathLike, run_path: str = "") -> Path:
    """One ONNX file for a ``--bootstrap residual`` run's actor: the hybrid export's inputs plus ``obs`` (1, 431),
    outputs joint_targets, command, memory_out and actions (the residual, fed back as the observation's last
    action)."""
    import dataclasses
    import json

    from textop.onnx_io import export_with_metadata
    from textop.tracker.env import obs_layout
    from textop.tracker.hybrid_export import (
        INPUTS,
        example_inputs,
        float32_inverse_trig,
        hybrid_graph,
        hybrid_metadata,
    )

    if cfg.env.base != "hybrid":
        raise ValueError(f"{run_path} is not a residual run (env.base = {cfg.env.base!r}); use the plain export")
    hcfg = cfg.env.hybrid  # the base this run was trained on (runs written before it was recorded: the default)
    module = ResidualGraph(hybrid_graph(hcfg), NormalizedPolicy(actor), cfg.env.residual_scale).eval()
    example = (*example_inputs(hcfg), torch.zeros(1, obs_layout(cfg.env.obs.future_steps).actor_dim))
    names = [*INPUTS, "obs"]
    outputs = ["joint_targets", "command", "memory_out", "actions"]
    metadata = {**policy_metadata(cfg, run_path), **hybrid_metadata(hcfg), "format": RESIDUAL_FORMAT,
                "residual_scale": f"{cfg.env.residual_scale:g}", "inputs": ",".join(names),
                "outputs": ",".join(outputs), "hybrid_config": json.dumps(dataclasses.asdict(hcfg))}  # fmt: skip
    return export_with_metadata(module, example, out, names, outputs, metadata, float32_inverse_trig())


def export_wbt_run(actor, cfg, out: str | os.PathLike, run_path: str = "", iteration: int = -1,
                   stats: dict | None = None) -> Path:  # fmt: skip
    """A ``--init-from wbt`` run's actor as a ``textop-wbt-1`` file (the wbt controller's whole graph: observation
    building, lag, action rule; its fine-tuned weights), which ``--controller tracker --policy FILE`` runs through
    the deploy-side ``textop.control.wbt.ExportedWbtController``."""
    from textop.tracker.wbt_export import export_wbt, wbt_actor_from_model

    stats = stats or {}
    meta = {"run_path": run_path, "preset": cfg.preset, "fine_tuned_from": "wbt", "iteration": str(iteration),
            "samples": str(int(stats.get("steps", 0))), "train_hours": f"{stats.get('wall_s', 0.0) / 3600:.3f}",
            "embedded_policy": "fine-tuned by PPO (textop track train --init-from wbt) from the actor of "
                               "holosoma_inference/models/wbt/ppo_g1_29dof_dancing.onnx"}  # fmt: skip
    return export_wbt(out, wbt_actor_from_model(actor), meta)

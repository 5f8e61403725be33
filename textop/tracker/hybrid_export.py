"""``textop track export --controller hybrid``: the whole hybrid controller as one ONNX graph.

The graph is ``hybrid_step`` traced with torch (the same function the runtime runs with numpy) with the
locomotion prior's MLP re-embedded from its ONNX weights, so the deploy side stays "one ONNX file":

inputs (float64, one robot): dof_pos, dof_vel (1,29); base_quat (1,4) wxyz; base_ang_vel (1,3) pelvis gyro;
root_pos (1,3) and pos_known (1,1: 1 in simulation, 0 on a robot without odometry); ref_root_pos (1,K,3),
ref_root_quat (1,K,4), ref_dof_pos (1,K,29): the next K reference frames; memory (1,M) and reset (1,1)
(1 on the first tick: the memory is then built from this tick's inputs).
outputs: joint_targets (1,29) for PD with the metadata's kp/kd; command (1,3) the prior's vx, vy, yaw rate;
memory (1,M) to feed back next tick.

Torch is imported here, never on the deploy path (textop.control.hybrid runs the file with onnxruntime).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import torch
from torch import nn

from textop.control import loco
from textop.control.hybrid import MEMORY_DIM, HybridConfig, hybrid_gains, hybrid_step, reset_memory
from textop.robot import JOINT_NAMES

INPUTS = ("dof_pos", "dof_vel", "base_quat", "base_ang_vel", "root_pos", "pos_known", "ref_root_pos",
          "ref_root_quat", "ref_dof_pos", "memory", "reset")  # fmt: skip
OUTPUTS = ("joint_targets", "command", "memory_out")
FORMAT = "textop-hybrid-1"


class HybridGraph(nn.Module):
    def __init__(self, config: HybridConfig, command_low: np.ndarray, command_high: np.ndarray):
        super().__init__()
        self.config = config
        self.prior = loco.PriorMLP(config.prior)  # traced: its weights are embedded as the graph's constants
        self.register_buffer("low", torch.tensor(command_low, dtype=torch.float64)[None])
        self.register_buffer("high", torch.tensor(command_high, dtype=torch.float64)[None])

    def forward(self, dof_pos, dof_vel, base_quat, base_ang_vel, root_pos, pos_known, ref_root_pos, ref_root_quat,
                ref_dof_pos, memory, reset):  # fmt: skip
        memory = reset_memory(memory, reset, base_quat, root_pos, pos_known, ref_root_pos, ref_root_quat,
                              self.config.dt)  # fmt: skip
        return hybrid_step(self.config, self.prior, dof_pos, dof_vel, base_quat, base_ang_vel, root_pos, pos_known,
                           ref_root_pos, ref_root_quat, ref_dof_pos, memory, self.low, self.high)  # fmt: skip


@contextlib.contextmanager
def float32_inverse_trig():
    """ONNX Runtime's CPU Atan/Asin take float32 only: trace those two in float32 (yaw then agrees with the
    float64 Python controller to ~1e-7 rad) and everything else in float64. Every single-file controller export
    (this one, textop.tracker.wbt_export) traces under it."""
    atan2, asin = torch.atan2, torch.asin
    torch.atan2 = lambda y, x: atan2(y.float(), x.float()).to(y.dtype)
    torch.asin = lambda x: asin(x.float()).to(x.dtype)
    try:
        yield
    finally:
        torch.atan2, torch.asin = atan2, asin


def hybrid_graph(cfg: HybridConfig) -> HybridGraph:
    """The hybrid controller as a torch module, its prior's weights and command ranges from the installed wheel."""
    prior = loco.LocoPolicy(cfg.prior)
    return HybridGraph(cfg, prior.command_low, prior.command_high)


def example_inputs(cfg: HybridConfig) -> tuple:
    """One robot's tensors in ``INPUTS`` order (what the graph is traced on)."""
    k = cfg.window
    z = lambda *s: torch.zeros(*s, dtype=torch.float64)  # noqa: E731
    quat = torch.tensor([[1.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
    one = torch.ones(1, 1, dtype=torch.float64)
    return (
        z(1, 29),
        z(1, 29),
        quat,
        z(1, 3),
        z(1, 3),
        one,
        z(1, k, 3),
        quat[:, None].repeat(1, k, 1),
        z(1, k, 29),
        z(1, MEMORY_DIM),
        one,
    )


def hybrid_metadata(cfg: HybridConfig) -> dict[str, str]:
    """What a runner of any graph with the hybrid inside needs: window, memory size, rate, the prior's credit."""
    return {
        "window": str(cfg.window),
        "memory_dim": str(MEMORY_DIM),
        "policy_dt": f"{cfg.dt:g}",
        "top_speed": f"{loco.TOP_SPEED[cfg.prior]:g}",
        "speed_envelope": loco.ENVELOPE[cfg.prior].csv(),  # forward, backward, sideways m/s
        "arm_gravity_ff": "1" if cfg.arm_gravity else "0",  # the runner adds the arms' gravity torque
        "embedded_prior": f"{loco.PRIORS[cfg.prior]} from {loco.PACKAGE}",
        "embedded_prior_license": loco.LICENSE,
    }


def export_hybrid(out: str | os.PathLike, config: HybridConfig | None = None) -> Path:
    """Write the hybrid controller's single-file ONNX graph (atomically) with its metadata."""
    from textop.onnx_io import export_with_metadata

    cfg = config or HybridConfig()
    module = hybrid_graph(cfg).eval()
    example = example_inputs(cfg)
    kp, kd = hybrid_gains(cfg)
    metadata = {
        "format": FORMAT,
        "joint_names": ",".join(JOINT_NAMES),
        "joint_stiffness": ",".join(f"{v:.9g}" for v in kp),
        "joint_damping": ",".join(f"{v:.9g}" for v in kd),
        **hybrid_metadata(cfg),
        "inputs": ",".join(INPUTS),
        "outputs": ",".join(OUTPUTS),
        "hybrid_config": json.dumps(dataclasses.asdict(cfg)),
    }

    return export_with_metadata(module, example, out, INPUTS, OUTPUTS, metadata, float32_inverse_trig())

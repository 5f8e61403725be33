"""holosoma's whole-body tracking policy on the training side: its actor rebuilt in torch, its embedded dance as
a Motion, and ``textop track export --controller wbt`` (the whole controller as one ONNX graph).

The actor is rebuilt from the file's initializers (obs normaliser mean and divisor, four Gemm layers, ELU):
``build_wbt_actor()`` gives a torch module equal to the ONNX's ``actions`` (the warm start of a fine-tuning
run). The export traces ``textop.control.wbt.wbt_step`` (the function the runtime runs with numpy) around that
actor, without the embedded dance and ``time_step``:

inputs (float64, one robot): dof_pos, dof_vel (1,29); base_quat (1,4) wxyz; base_ang_vel (1,3) pelvis gyro;
ref_root_quat (1,4), ref_dof_pos (1,29), ref_dof_vel (1,29): the reference's current frame; memory (1,M) and
reset (1,1) (1 on the first tick: the memory is then built from this tick's inputs); a fine-tuned run that reads
its drift (``env.obs.wbt_anchor``) also takes root_pos and ref_root_pos (1,3): the robot's and the reference's
pelvis positions (equal where the position is not measured).
outputs: joint_targets (1,29) for PD with the metadata's kp/kd; actions (1,29) clipped raw actions; memory (1,M).

Torch is imported here, never on the deploy path (textop.control.wbt runs the file with onnxruntime).
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
from torch import nn

from textop.control import wbt as W
from textop.robot import JOINT_NAMES
from textop.tracker.hybrid_export import float32_inverse_trig

INPUTS = ("dof_pos", "dof_vel", "base_quat", "base_ang_vel", "ref_root_quat", "ref_dof_pos", "ref_dof_vel", "memory",
          "reset")  # fmt: skip
ANCHOR_INPUTS = ("root_pos", "ref_root_pos")
OUTPUTS = ("joint_targets", "actions", "memory_out")
_ACTOR = "_wrapped_actor.actor."


@lru_cache(maxsize=2)
def wbt_actor_params(path: str | None = None) -> dict[str, np.ndarray]:
    """{"mean", "div", "layers": [(W, b), ...]} of the WBT file's actor: obs -> (obs - mean) / div -> Gemm/ELU
    stack (y = x W^T + b). Refuses a graph whose actor is not that."""
    import onnx
    from onnx import numpy_helper

    path = path or str(W.wbt_path())
    graph = onnx.load(path).graph
    inits = {i.name: numpy_helper.to_array(i) for i in graph.initializer}
    nodes = {n.output[0]: n for n in graph.node}
    # Walk back from "actions" to "obs": Gemm (ELU Gemm)* <- Div <- Sub(obs, mean).
    layers, name = [], "actions"
    while True:
        node = nodes[name]
        if node.op_type == "Gemm":
            attrs = {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}
            if attrs.get("alpha", 1.0) != 1.0 or attrs.get("beta", 1.0) != 1.0:
                raise ValueError(f"{path}: unexpected Gemm attributes {attrs}")
            w = inits[node.input[1]]
            layers.append(((w if attrs.get("transB", 0) else w.T).astype(np.float32), inits[node.input[2]]))
            name = node.input[0]
        elif node.op_type == "Elu":
            if dict((a.name, a.f) for a in node.attribute).get("alpha", 1.0) != 1.0:
                raise ValueError(f"{path}: ELU with alpha != 1")
            name = node.input[0]
        elif node.op_type == "Div":
            div = inits[node.input[1]]
            sub = nodes[node.input[0]]
            if sub.op_type != "Sub" or sub.input[0] != "obs":
                raise ValueError(f"{path}: the normaliser does not read obs directly")
            mean = inits[sub.input[1]]
            break
        else:
            raise ValueError(f"{path}: unexpected {node.op_type} node in the actor")
    layers.reverse()
    if layers[0][0].shape[1] != W.OBS_DIM or layers[-1][0].shape[0] != 29:
        raise ValueError(f"{path}: actor {layers[0][0].shape[1]} -> {layers[-1][0].shape[0]}, expected 154 -> 29")
    return {"mean": mean.astype(np.float32).reshape(-1), "div": div.astype(np.float32).reshape(-1),
            "layers": [(w, b.astype(np.float32)) for w, b in layers]}  # fmt: skip


class WbtActor(nn.Module):
    """The WBT actor in float32: normaliser (buffers, not trained) then the MLP (``net``, trainable), as the
    ONNX computes it. ``forward(obs (N, 154)) -> actions (N, 29)`` (unclipped)."""

    def __init__(self, params: dict):
        super().__init__()
        self.register_buffer("obs_mean", torch.from_numpy(params["mean"].copy()))
        self.register_buffer("obs_div", torch.from_numpy(params["div"].copy()))
        layers = []
        for i, (w, b) in enumerate(params["layers"]):
            lin = nn.Linear(w.shape[1], w.shape[0])
            lin.weight.data, lin.bias.data = torch.from_numpy(w.copy()), torch.from_numpy(b.copy())
            layers += [lin] if i == 0 else [nn.ELU(), lin]
        self.net = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net((obs.float() - self.obs_mean) / self.obs_div)


def build_wbt_actor(path: str | os.PathLike | None = None) -> WbtActor:
    """A fresh torch copy of the WBT file's actor (equal to its ``actions`` output to float32 rounding)."""
    return WbtActor(wbt_actor_params(str(path) if path else None))


def embedded_dance(path: str | os.PathLike | None = None):
    """The dance the WBT file was trained on (its ``time_step``-indexed constants) as a 50-Hz Motion with the
    pelvis as root: the torso orientation/position it stores, taken back through the waist joints."""
    import onnx
    from onnx import numpy_helper

    from textop.geometry import quat_conj, quat_mul, xyzw_to_wxyz
    from textop.motion import Motion
    from textop.robot import fk_mujoco

    graph = onnx.load(str(path or W.wbt_path())).graph
    consts = {n.output[0]: numpy_helper.to_array(n.attribute[0].t) for n in graph.node if n.op_type == "Constant"}
    table = {n.output[0]: consts[n.input[0]] for n in graph.node if n.op_type == "Gather"}
    dof = table["joint_pos"].astype(np.float64)
    torso_q = xyzw_to_wxyz(table["ref_quat_xyzw"].astype(np.float64))
    waist = W.torso_quat(np.tile([1.0, 0.0, 0.0, 0.0], (len(dof), 1)), dof)  # pelvis -> torso rotation
    pelvis_q = quat_mul(torso_q, quat_conj(waist))
    pelvis_q /= np.linalg.norm(pelvis_q, axis=-1, keepdims=True)
    torso_at_origin = fk_mujoco(np.zeros((len(dof), 3)), pelvis_q, dof)[0][:, _torso_index()]
    root = table["ref_pos_xyz"].astype(np.float64) - torso_at_origin
    return Motion(fps=50.0, root_pos=root, root_quat=pelvis_q, dof_pos=dof, source="holosoma wbt dance")


def _torso_index() -> int:
    from textop.robot import BODY_NAMES

    return BODY_NAMES.index("torso_link")


def anchored(actor: WbtActor) -> bool:
    """Whether the actor reads the anchor error after the contract's 154 inputs."""
    width = actor.obs_mean.shape[-1]
    if width not in (W.OBS_DIM, W.OBS_DIM + W.ANCHOR_TERM[1]):
        raise ValueError(f"a wbt actor reads {W.OBS_DIM} or {W.OBS_DIM + W.ANCHOR_TERM[1]} inputs, this one {width}")
    return width > W.OBS_DIM


class WbtGraph(nn.Module):
    def __init__(self, actor: WbtActor):
        super().__init__()
        self.actor = actor

    def forward(self, dof_pos, dof_vel, base_quat, base_ang_vel, ref_root_quat, ref_dof_pos, ref_dof_vel, memory,
                reset, root_pos=None, ref_root_pos=None):  # fmt: skip
        fresh = W.initial_memory(base_quat, dof_pos, ref_root_quat, ref_dof_pos, ref_dof_vel)
        memory = torch.where(reset > 0.5, fresh, memory)
        policy = lambda obs: self.actor(obs).double()  # noqa: E731
        anchor = None if root_pos is None else W.anchor_error(base_quat, root_pos, ref_root_pos)
        return W.wbt_step(policy, dof_pos, dof_vel, base_quat, base_ang_vel, ref_root_quat, ref_dof_pos, ref_dof_vel,
                          memory, anchor=anchor)  # fmt: skip


def example_inputs(with_anchor: bool = False) -> tuple:
    z = lambda *s: torch.zeros(*s, dtype=torch.float64)  # noqa: E731
    quat = torch.tensor([[1.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
    out = (z(1, 29), z(1, 29), quat, z(1, 3), quat.clone(), z(1, 29), z(1, 29), z(1, W.MEMORY_DIM),
           torch.ones(1, 1, dtype=torch.float64))  # fmt: skip
    return out + ((z(1, 3), z(1, 3)) if with_anchor else ())


def wbt_metadata(with_anchor: bool = False) -> dict[str, str]:
    csv = lambda v: ",".join(f"{x:.9g}" for x in v)  # noqa: E731
    policy = W.WbtPolicy()
    layout = " | ".join(f"{name}({width})" for name, width in W.actor_terms(with_anchor))
    return {
        "format": W.FORMAT,
        "joint_names": ",".join(JOINT_NAMES),
        "joint_stiffness": csv(policy.kp),
        "joint_damping": csv(policy.kd),
        "default_joint_pos": csv(W.WBT_DEFAULT_DOF_POS),
        "action_scale": csv(W.WBT_ACTION_SCALE),
        "action_clip": f"{W.ACTION_CLIP:g}",
        "action_rule": "joint_targets = default_joint_pos + clip(actions, +-action_clip) * action_scale; PD only",
        "obs_layout": layout + " (sorted by name, scale 1; dof_pos minus default_joint_pos; base_ang_vel: pelvis "
        "gyro; motion_command: reference joint pos then vel; motion_ref_ori_b: R(q_robot_torso^-1 q_ref_torso)"
        "[:, :2] row by row, torso_link orientations, each with its own start yaw removed"
        + ("; anchor_pos_b: ref_root_pos - root_pos, planar, in the robot's heading frame, clipped to "
           f"+-{W.ANCHOR_CLIP:g} m)" if with_anchor else ")"),
        "reference_lag": "1 (the actor sees the reference frame of the previous tick; the first tick sees the "
        "current one)",
        "window": "1",
        "memory_dim": str(W.MEMORY_DIM),
        "memory_layout": ",".join(f"{n}({w})" for n, w in W.MEMORY_FIELDS),
        "policy_dt": f"{W.POLICY_DT:g}",
        "inputs": ",".join(INPUTS + (ANCHOR_INPUTS if with_anchor else ())),
        "outputs": ",".join(OUTPUTS),
        "embedded_policy": f"{W.SOURCE} from {W.PACKAGE} (actor only; its embedded dance and time_step dropped)",
        "embedded_policy_license": W.LICENSE,
    }


def export_wbt(out: str | os.PathLike, actor: WbtActor | None = None, metadata: dict[str, str] | None = None) -> Path:
    """Write the wbt controller's single-file ONNX graph (atomically) with its metadata: holosoma's actor, or a
    fine-tuned ``actor`` (``textop track export RUN`` of a ``--init-from wbt`` run) with ``metadata`` added."""
    from textop.onnx_io import export_with_metadata

    module = WbtGraph(actor if actor is not None else build_wbt_actor()).eval()
    extra = anchored(module.actor)
    meta = {**wbt_metadata(extra), **(metadata or {})}
    return export_with_metadata(module, example_inputs(extra), out, INPUTS + (ANCHOR_INPUTS if extra else ()), OUTPUTS,
                                meta, float32_inverse_trig())  # fmt: skip


# ---------------------------------------------------------------------------------------------- fine-tuning
def load_into_model(model, params: dict | None = None) -> None:
    """Make rsl-rl's actor ``model`` (MLPModel, 154 -> 512-256-128 ELU -> 29, with an observation normaliser)
    compute the WBT actor: its MLP weights copied, the normaliser set to the file's mean and divisor and frozen
    (``freeze_normalizer``; the network was trained on those statistics). A model that also reads the anchor error
    (156 inputs) gets zero weights on it (mean 0, divisor ``ANCHOR_DIV``): it starts exactly as the WBT actor."""
    wbt = WbtActor(params or wbt_actor_params(None))
    state = wbt.net.state_dict()
    mean, div = wbt.obs_mean, wbt.obs_div
    extra = model.mlp[0].in_features - W.OBS_DIM
    if extra == W.ANCHOR_TERM[1]:
        state["0.weight"] = torch.cat([state["0.weight"], torch.zeros(state["0.weight"].shape[0], extra)], dim=1)
        mean, div = torch.cat([mean, torch.zeros(extra)]), torch.cat([div, torch.full((extra,), W.ANCHOR_DIV)])
    try:
        model.mlp.load_state_dict(state)
    except RuntimeError as e:
        raise ValueError(f"the run's actor is not the WBT network (154 [+2] -> 512-256-128 ELU -> 29): {e}") from None
    norm = model.obs_normalizer
    with torch.no_grad():
        norm._mean.copy_(mean[None])
        norm._std.copy_(div[None] - norm.eps)  # forward divides by _std + eps
        norm._var.copy_(norm._std**2)
    freeze_normalizer(model)


def freeze_normalizer(model) -> None:
    """No statistics updates from here on (``until`` = 0 stops EmpiricalNormalization.update); not saved in the
    state dict, so the trainer calls it again on resume."""
    model.obs_normalizer.until = 0


def wbt_actor_from_model(model) -> WbtActor:
    """A WbtActor (what export_wbt embeds) equal to a fine-tuned rsl-rl actor's deterministic output."""
    norm = model.obs_normalizer
    layers = [m for m in model.mlp if isinstance(m, nn.Linear)]
    params = {"mean": norm._mean.detach().reshape(-1).numpy().copy(),
              "div": (norm._std + norm.eps).detach().reshape(-1).numpy().copy(),
              "layers": [(m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
                         for m in layers]}  # fmt: skip
    return WbtActor(params)

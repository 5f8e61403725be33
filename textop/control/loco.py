"""A pretrained G1 walking policy (the locomotion prior) and its exact observation/action contract.

The prior is a velocity-command policy from the ``holosoma-inference`` wheel (Apache-2.0, Amazon FAR):
100-d observation -> 29 actions at 50 Hz. We locate its ONNX files without importing the package (its
declared dependencies are not installed: scripts/setup installs it ``--no-deps``).

Contract (read from holosoma's policy code and checked by running it in our MuJoCo G1):
- observation terms are concatenated in **alphabetical order of their names** (``LOCO_OBS_TERMS``);
- joint target = default pose + 0.25 * clip(action, +-100), PD with the G1's gains, no feed-forward;
- a 1-Hz gait clock of two phases, started at (0, pi), held at (pi, pi) while the command is zero.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from textop.control import holosoma
from textop.control.envelope import SpeedEnvelope
from textop.geometry import quat_rotate_inverse
from textop.robot import DEFAULT_DOF_POS, JOINT_NAMES

PACKAGE, LICENSE = holosoma.PACKAGE, holosoma.LICENSE
PRIORS = {"ppo": "ppo_g1_29dof.onnx", "fastsac": "fastsac_g1_29dof.onnx"}
# m/s the hybrid walks behind a straight reference, by direction (bench/hybrid.py --envelope): forward at the
# prior's top command (reference-facts §9), backward and sideways the fastest reference it still keeps pace with.
# The runtime limits the reference to this envelope (textop.runtime.governor).
ENVELOPE = {"ppo": SpeedEnvelope(forward=0.55, backward=0.30, sideways=0.20),
            "fastsac": SpeedEnvelope(forward=0.73, backward=0.35, sideways=0.25)}  # fmt: skip
TOP_SPEED = {name: e.forward for name, e in ENVELOPE.items()}

# (name, width, scale): the order the network was trained with, i.e. sorted by name.
LOCO_OBS_TERMS: tuple[tuple[str, int, float], ...] = (
    ("actions", 29, 1.0),  # previous clipped action
    ("base_ang_vel", 3, 0.25),  # pelvis-frame gyro
    ("command_ang_vel", 1, 1.0),  # yaw rate, rad/s
    ("command_lin_vel", 2, 1.0),  # vx, vy in the heading frame, m/s
    ("cos_phase", 2, 1.0),
    ("dof_pos", 29, 1.0),  # joint position - default pose
    ("dof_vel", 29, 0.05),
    ("projected_gravity", 3, 1.0),  # gravity direction in the pelvis frame
    ("sin_phase", 2, 1.0),
)
LOCO_OBS_DIM = sum(w for _, w, _ in LOCO_OBS_TERMS)
LOCO_DEFAULT_DOF_POS = DEFAULT_DOF_POS  # the prior's default pose is the G1 knees-bent stand (checked in tests)
LOCO_ACTION_SCALE = 0.25
LOCO_ACTION_CLIP = 100.0
GAIT_HZ = 1.0
STAND_EPS = 0.01  # |command| below this on every component: stand still (gait clock held)


def prior_dir() -> Path:
    """Folder with the G1 loco ONNX files inside the installed holosoma-inference wheel (not imported)."""
    return holosoma.models_dir("loco/g1_29dof", "the locomotion prior")


def prior_path(name: str = "ppo") -> Path:
    return holosoma.model_file(prior_dir(), name, PRIORS, "locomotion prior")


def prior_available(name: str = "ppo") -> bool:
    return holosoma.installed(prior_path, name)


def loco_observation(terms: dict, order=None):
    """Concatenate scaled terms (each (N, width)) in the contract's order (or ``order``, for tests)."""
    from textop.geometry.rotations import array_namespace

    spec = {name: (width, scale) for name, width, scale in LOCO_OBS_TERMS}
    names = order or [name for name, _, _ in LOCO_OBS_TERMS]
    parts = []
    for name in names:
        width, scale = spec[name]
        x = terms[name]
        if x.shape[-1] != width:
            raise ValueError(f"loco observation term {name} has width {x.shape[-1]}, the contract says {width}")
        parts.append(x * scale if scale != 1.0 else x)
    return array_namespace(parts[0]).concat(parts, axis=-1)


def projected_gravity(base_quat):
    """Unit gravity (0, 0, -1) in the pelvis frame, (N, 3)."""
    g = base_quat[..., 1:] * 0.0
    g[..., 2] = -1.0
    return quat_rotate_inverse(base_quat, g)


def all_last(xp, b):
    """``b.all`` over the last axis, kept (N, 1), for numpy and torch alike."""
    return b.all(axis=-1, keepdims=True) if xp is np else b.all(dim=-1, keepdim=True)


def advance_gait_clock(phase, standing, command, dt: float = 0.02):
    """holosoma's gait clock, batched: returns (phase (N,2), standing (N,1) as 0/1).

    The phases advance 2 pi GAIT_HZ dt and wrap to [-pi, pi); a zero command holds both at pi, and the
    first moving tick after a stand restarts them at (0, pi)."""
    from textop.geometry.rotations import array_namespace

    xp = array_namespace(phase)
    moving = ~all_last(xp, xp.abs(command) < STAND_EPS)
    stepped = xp.remainder(phase + 2 * math.pi * GAIT_HZ * dt + math.pi, 2 * math.pi) - math.pi
    start = phase * 0.0
    start[..., 1] = math.pi
    held = phase * 0.0 + math.pi
    restarted = xp.where(standing > 0.5, start, stepped)
    new_phase = xp.where(moving, restarted, held)
    return new_phase, 1.0 - moving * 1.0


class LocoPolicy:
    """ONNX Runtime session of a loco prior: ``actions = policy(obs)`` for (N, 100) observations."""

    def __init__(self, name: str = "ppo", threads: int = 1, path: str | Path | None = None):
        from textop.onnx_io import metadata, session

        self.name = name
        self.path = Path(path) if path else prior_path(name)
        self.session = session(self.path, threads)
        self.meta = metadata(self.session)
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        if inp.shape[-1] != LOCO_OBS_DIM:
            raise ValueError(f"{self.path}: expects {inp.shape[-1]}-d observations, the contract has {LOCO_OBS_DIM}")
        names = tuple(json.loads(self.meta["dof_names"])) if "dof_names" in self.meta else JOINT_NAMES
        if names != JOINT_NAMES:
            raise ValueError(f"{self.path}: joint order {names[:3]}... differs from the G1's")
        ranges = json.loads(self.meta.get("command_ranges", "{}"))
        self.command_low = np.array([ranges.get(k, [-1.0, 1.0])[0] for k in ("lin_vel_x", "lin_vel_y", "ang_vel_yaw")])
        self.command_high = np.array([ranges.get(k, [-1.0, 1.0])[1] for k in ("lin_vel_x", "lin_vel_y", "ang_vel_yaw")])
        self.kp = np.array(json.loads(self.meta["kp"])) if "kp" in self.meta else None
        self.kd = np.array(json.loads(self.meta["kd"])) if "kd" in self.meta else None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        # The shipped graphs have a fixed batch of 1.
        rows = [self.session.run(None, {self.input_name: obs[i : i + 1]})[0] for i in range(len(obs))]
        return np.concatenate(rows, axis=0).astype(np.float64)


@lru_cache(maxsize=4)
def prior_weights(name: str = "ppo") -> list[tuple[np.ndarray, np.ndarray]]:
    """(W, b) of each Gemm of the prior's MLP (y = x W^T + b), ELU between them: what the export re-embeds."""
    import onnx
    from onnx import numpy_helper

    graph = onnx.load(str(prior_path(name))).graph
    inits = {i.name: numpy_helper.to_array(i) for i in graph.initializer}
    ops = [n.op_type for n in graph.node]
    if any(op not in ("Gemm", "Elu") for op in ops) or ops[-1] != "Gemm":
        raise ValueError(f"{prior_path(name)}: expected an MLP of Gemm/Elu nodes, got {sorted(set(ops))}")
    layers = []
    for node in graph.node:
        if node.op_type != "Gemm":
            continue
        attrs = {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}
        w = inits[node.input[1]]
        if not attrs.get("transB", 0):
            w = w.T
        layers.append((w.astype(np.float32), inits[node.input[2]].astype(np.float32)))
    return layers


class PriorMLP:
    """The prior's Gemm/ELU stack, defined once from its ONNX weights (``prior_weights``), in float32 as the file
    computes it: ``(N, 100) -> (N, 29)`` for numpy arrays (the batched residual training base) and for torch
    tensors (the hybrid export traces it, embedding the same weights). Raises ValueError for a prior that is not
    a plain MLP (FastSAC's normalisation layers): run that one through ``LocoPolicy``."""

    def __init__(self, name: str = "ppo"):
        self.layers = prior_weights(name)
        self._torch = None

    def __call__(self, obs):
        from textop.geometry.rotations import array_namespace

        if array_namespace(obs) is np:
            x = np.asarray(obs, dtype=np.float32)
            for i, (w, b) in enumerate(self.layers):
                if i:
                    x = np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))  # ELU
                x = x @ w.T + b
            return x.astype(np.float64)
        import torch  # only when called with tensors: the export, never the deploy path

        if self._torch is None:
            self._torch = [(torch.from_numpy(w.copy()), torch.from_numpy(b.copy())) for w, b in self.layers]
        x = obs.float()
        for i, (w, b) in enumerate(self._torch):
            if i:
                x = torch.nn.functional.elu(x)
            x = torch.addmm(b, x, w.T)  # one Gemm per layer, as in the prior's own graph
        return x.double()

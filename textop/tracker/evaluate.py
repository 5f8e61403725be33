"""Run an ONNX tracking policy in the MuJoCo env on whole clips and score it with the paper's metrics.

All clips run side by side (one env each) from their first frame, with the robot placed exactly on
the reference; no observation noise. A clip ends at its last frame or when it falls (a training
termination fires: pelvis height / orientation / end-effector height off by the table's thresholds).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from pathlib import Path

import numpy as np
import torch

from textop.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES
from textop.tracker import metrics as M
from textop.tracker.config import EnvConfig, ResetConfig
from textop.tracker.env import TrackingEnv
from textop.tracker.motion_lib import MotionLibrary, read_motion_paths

log = logging.getLogger(__name__)

ASSET_DIR = Path(__file__).resolve().parents[1] / "assets" / "tracker"


def bundled_policy() -> Path:
    path = ASSET_DIR / "policy.onnx"
    if not path.is_file():
        raise FileNotFoundError(f"no bundled tracker policy at {path} yet; pass --policy PATH.onnx")
    return path


class OnnxPolicy:
    """ONNX Runtime session + the metadata that configures the env around it."""

    def __init__(self, path: str | os.PathLike, threads: int = 1):
        import onnxruntime as ort

        if not Path(path).is_file():
            raise FileNotFoundError(f"no tracker policy at {path}")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        self.path = Path(path)
        self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        self.meta = dict(self.session.get_modelmeta().custom_metadata_map)
        names = tuple(self.meta.get("joint_names", "").split(","))
        if names != JOINT_NAMES:
            raise ValueError(f"{path}: joint order in the metadata does not match the G1's ({names[:3]}...)")
        self.obs_dim = int(self.meta["observation_dim"])
        self.future_steps = int(self.meta.get("future_steps", 5))
        self.anchor = self.meta.get("anchor_body_name", "pelvis")
        self.privileged = self.meta.get("privileged", "false") == "true"

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.session.run(None, {"obs": np.asarray(obs, dtype=np.float32)})[0]


def standing_motion(seconds: float, fps: float = 50.0) -> Motion:
    """The default knees-bent pose held still (for the push-robustness check)."""
    n = int(round(seconds * fps)) + 1
    return Motion(fps=fps, root_pos=np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (n, 1)),
                  root_quat=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), dof_pos=np.tile(DEFAULT_DOF_POS, (n, 1)),
                  source="stand")  # fmt: skip


def windows(motions: list[tuple[str, Motion]], window_s: float | None, min_s: float = 2.0):
    """Cut clips into consecutive windows of ``window_s`` (the last one kept if >= min_s)."""
    if not window_s:
        return motions
    out = []
    for name, m in motions:
        n = int(round(window_s * m.fps))
        for k, a in enumerate(range(0, m.num_frames, n)):
            b = min(a + n, m.num_frames)
            if (b - a) / m.fps >= min_s:
                out.append((f"{name}@{k}", m.slice(a, b)))
    return out


def eval_env_config(policy: OnnxPolicy, num_envs: int, dr: bool, longest_s: float, **terminations) -> EnvConfig:
    cfg = EnvConfig(num_envs=num_envs)
    cfg.obs = dataclasses.replace(cfg.obs, noise=False, future_steps=policy.future_steps, anchor_body=policy.anchor,
                                  privileged_actor=policy.privileged)  # fmt: skip
    cfg.reset = ResetConfig(0.0, 0.0, 0.0, 0.0, (0.0,) * 6, 0.0)
    cfg.dr = dataclasses.replace(cfg.dr, enabled=dr, push=dr)
    cfg.terminations = dataclasses.replace(cfg.terminations, episode_s=longest_s + 1.0, **terminations)
    return cfg


def run_policy(policy: OnnxPolicy, motions: list[tuple[str, Motion]], dr: bool = False, seed: int = 0,
               **terminations):  # fmt: skip
    """Roll out every clip; returns per-clip (name, pol_pos, ref_pos, fell), each clip's executed qpos, the library.

    ``terminations`` override TerminationConfig fields (e.g. ``ee_height=False`` for relaxed checks).
    """
    lib = MotionLibrary(motions)
    n = lib.num_clips
    cfg = eval_env_config(policy, n, dr, float(lib.clip_length.max() / lib.fps), **terminations)
    env = TrackingEnv(cfg, lib, seed=seed)
    try:
        env.auto_reset = False
        ids = np.arange(n)
        env.reset(ids, clip=ids, frame=np.zeros(n, dtype=np.int64))
        obs = env.observe()
        pol = [[env.sim.xpos[i].copy()] for i in ids]
        ref = [[lib.body_pos[lib.clip_start[i]].astype(np.float64)] for i in ids]
        qpos = [[env.sim.qpos[i].copy()] for i in ids]
        active = np.ones(n, dtype=bool)
        fell = np.zeros(n, dtype=bool)
        for _ in range(int(lib.clip_length.max()) - 1):
            actions = policy(obs["actor"].numpy())
            obs, _, done, extras = env.step(torch.from_numpy(actions))
            done = done.numpy()
            terminated = done & ~extras["time_outs"].numpy()
            rows = lib.rows(env.clip, env.frame)
            for i in np.flatnonzero(active):
                pol[i].append(env.sim.xpos[i].copy())
                ref[i].append(lib.body_pos[rows[i]].astype(np.float64))
                qpos[i].append(env.sim.qpos[i].copy())
            fell |= terminated & active
            active &= ~done
            if not active.any():
                break
        results = [(lib.clips[i].name, np.stack(pol[i]), np.stack(ref[i]), bool(fell[i])) for i in ids]
        return results, [np.stack(q) for q in qpos], lib
    finally:
        env.close()


def executed_motion(qpos: np.ndarray, fps: float = 50.0) -> Motion:
    """The motion the simulated robot actually performed (recorded qpos rows)."""
    return Motion(fps=fps, root_pos=qpos[:, :3], root_quat=qpos[:, 3:7], dof_pos=qpos[:, 7:], source="executed")


def evaluate(policy: str | os.PathLike = "default", motions=None, dr: bool = False, window_s: float | None = None,
             video: str | None = None, seed: int = 0, stand_s: float | None = None) -> dict:  # fmt: skip
    """Report dict: per clip and overall Succ, g-MPJPE, MPJPE, E_acc, E_vel (mm), falls."""
    path = bundled_policy() if policy in (None, "default") else Path(policy)
    if not path.is_file():
        raise FileNotFoundError(f"no policy file at {path}")
    pol = OnnxPolicy(path)
    clips: list[tuple[str, Motion]] = []
    if motions:
        clips += [(name, m) for name, m, _ in read_motion_paths(motions)]
    clips = windows(clips, window_s) if window_s else clips
    if stand_s:  # never windowed: standing the whole time under pushes is the check
        clips.append((f"stand_{stand_s:g}s", standing_motion(stand_s)))
    if not clips:
        raise ValueError("no motions to evaluate")
    log.info("evaluating %s on %d clip(s), DR %s", path.name, len(clips), "on" if dr else "off")
    results, qpos, lib = run_policy(pol, clips, dr=dr, seed=seed)
    per_clip = {}
    for name, p, r, fell in results:
        per_clip[name] = M.clip_metrics(p, r, fell)
    report = {"policy": str(path), "dr": dr, "seed": seed, "window_s": window_s,
              "overall": M.summarize(list(per_clip.values())), "per_clip": per_clip}  # fmt: skip
    if video:
        from textop.motion.render import render_motion

        render_motion(executed_motion(qpos[0], lib.fps), video, ghost=clips[0][1].slice(0, len(qpos[0])))
        report["video"] = str(video)
    return report

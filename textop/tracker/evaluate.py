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

from textop.control.tracker_policy import OnnxPolicy
from textop.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT
from textop.tracker import metrics as M
from textop.tracker.config import EnvConfig, ResetConfig
from textop.tracker.env import TrackingEnv
from textop.tracker.motion_lib import MotionLibrary, read_motion_paths

log = logging.getLogger(__name__)


class PolicyDriver:
    """Drives the env with an exported tracker: observation -> ONNX -> action."""

    name = "tracker"

    def __init__(self, policy: OnnxPolicy):
        self.policy = policy
        self.path = policy.path

    def reset(self, env: TrackingEnv) -> None:
        pass

    def step(self, env: TrackingEnv, obs):
        return env.step(torch.from_numpy(self.policy(obs["actor"].numpy())))


class ActorDriver:
    """Drives the env with a training run's torch actor (deterministic), in the run's own env kind (``base``):
    the evaluation ``textop track train --eval-motions`` logs while it trains."""

    name = "tracker"

    def __init__(self, actor, base: str = "none", future_steps: int = 5):
        self.actor, self.env_base, self.future_steps = actor, base, future_steps

    def reset(self, env: TrackingEnv) -> None:
        pass

    def step(self, env: TrackingEnv, obs):
        with torch.inference_mode():
            return env.step(self.actor(obs))


class HybridDriver:
    """Drives the env with the hybrid controller, batched over the envs (the same ``hybrid_step`` as at run time)."""

    name = "hybrid"

    def __init__(self, config=None):
        from textop.control.hybrid import HybridConfig

        self.config = config or HybridConfig()
        self.base = None

    def reset(self, env: TrackingEnv) -> None:
        from textop.tracker.residual import HybridBase

        self.base = HybridBase(env.num_envs, self.config)
        self.base.reset(env, np.arange(env.num_envs))

    def step(self, env: TrackingEnv, obs):
        return env.step_targets(self.base.targets(env))


class ResidualDriver:
    """Drives the env with a residual tracker's export through the deploy-side controller, one per robot."""

    name = "tracker"

    def __init__(self, path: Path):
        from textop.control.hybrid import ExportedResidualController

        self.path = path
        self.make = lambda: ExportedResidualController(path)
        self.controllers = []

    def reset(self, env: TrackingEnv) -> None:
        self.controllers = [self.make() for _ in range(env.num_envs)]

    def step(self, env: TrackingEnv, obs):
        from textop.robot.state import ReferenceWindow, RobotState

        k = self.controllers[0].window
        ref = env.lib.frame(env.lib.rows(env.clip[:, None], env.frame[:, None] + np.arange(k)))
        targets = np.zeros((env.num_envs, 29))
        for i, ctrl in enumerate(self.controllers):
            window = ReferenceWindow(root_pos=ref["body_pos"][i, :, 0], root_quat=ref["body_quat"][i, :, 0],
                                     dof_pos=ref["dof_pos"][i], dof_vel=ref["dof_vel"][i])  # fmt: skip
            state = RobotState.from_mujoco(env.sim.qpos[i], env.sim.qvel[i])
            targets[i] = ctrl.act(state, window).q
        return env.step_targets(targets)


class WbtDriver:
    """Drives the env with holosoma's whole-body tracking policy fed the clips, batched over the envs (the same
    ``wbt_step`` as at run time). ``policy``: another actor with its input (N, 154) -> (N, 29), e.g. a
    fine-tuning run's (``actor_driver``); default the shipped ONNX."""

    name = "wbt"

    def __init__(self, policy=None, anchored: bool = False):
        from textop.control.wbt import WbtPolicy

        self.policy = policy if policy is not None else WbtPolicy()
        self.anchored = anchored  # the actor also reads its planar drift (env.obs.wbt_anchor)
        self.memory = None

    def _inputs(self, env: TrackingEnv):
        ref = env.lib.frame(env.lib.rows(env.clip, env.frame))
        q, v = env.sim.qpos, env.sim.qvel
        return (q[:, 7:36], v[:, 6:35], q[:, 3:7], v[:, 3:6]), (ref["body_quat"][:, 0], ref["dof_pos"], ref["dof_vel"])

    def reset(self, env: TrackingEnv) -> None:
        from textop.control.wbt import initial_memory

        (dof, _, quat, _), ref = self._inputs(env)
        self.memory = initial_memory(quat, dof, *ref)

    def step(self, env: TrackingEnv, obs):
        from textop.control.wbt import anchor_error, wbt_step

        state, ref = self._inputs(env)
        anchor = None
        if self.anchored:
            ref_pos = env.lib.frame(env.lib.rows(env.clip, env.frame))["body_pos"][:, 0]
            anchor = anchor_error(env.sim.qpos[:, 3:7], env.sim.qpos[:, :3], ref_pos)
        targets, _, self.memory = wbt_step(self.policy, *state, *ref, self.memory, anchor=anchor)
        return env.step_targets(targets)


class TorchActorPolicy:
    """A training run's rsl-rl actor (deterministic) as a numpy function of the wbt input, for WbtDriver."""

    def __init__(self, actor):
        self.actor = actor

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        from tensordict import TensorDict

        x = torch.from_numpy(np.asarray(obs, dtype=np.float32))
        with torch.inference_mode():
            return self.actor(TensorDict({"actor": x}, batch_size=[len(x)])).double().numpy()


def actor_driver(actor, cfg):
    """The driver that evaluates a run's actor as it deploys: through the wbt contract (``wbt_step``, as the
    runtime runs it) for a ``--init-from wbt`` run, else in the run's own env kind."""
    if cfg.env.obs.actor == "wbt":
        return WbtDriver(TorchActorPolicy(actor), anchored=cfg.env.obs.wbt_anchor)
    return ActorDriver(actor, cfg.env.base, cfg.env.obs.future_steps)


class ExportedWbtDriver(ResidualDriver):
    """Drives the env with a ``textop-wbt-1`` file (the shipped policy's export or a fine-tuned run's) through the
    deploy-side controller, one per robot."""

    name = "tracker"

    def __init__(self, path: Path):
        from textop.control.wbt import ExportedWbtController

        self.path = path
        self.make = lambda: ExportedWbtController(path)
        self.controllers = []


def make_driver(controller: str = "tracker", policy: str | os.PathLike | None = None, hybrid=None):
    """The env driver of a controller: ``tracker`` (``policy`` ONNX, default bundled), ``hybrid`` (``hybrid``:
    its HybridConfig, default the runtime's) or ``wbt`` (``policy`` if it is a ``textop-wbt-1`` file, else the
    shipped policy)."""
    if controller == "hybrid":
        return HybridDriver(hybrid)
    if controller == "wbt":  # a wbt-format ``policy`` (a fine-tuned run's export); any other is the tracker row's
        from textop.onnx_io import file_format

        if policy is not None and not Path(policy).is_file():
            raise FileNotFoundError(f"no policy file at {policy}")
        wbt_file = policy is not None and file_format(Path(policy)) == "textop-wbt-1"
        return ExportedWbtDriver(Path(policy)) if wbt_file else WbtDriver()
    if controller != "tracker":
        raise ValueError(f"unknown controller {controller!r}; choose tracker, hybrid or wbt")
    from textop.bundled import bundled_policy_path

    path = bundled_policy_path() if policy is None else Path(policy)
    if not path.is_file():
        raise FileNotFoundError(
            f"no tracker policy at {path}" + ("; pass --policy PATH.onnx" if policy is None else "")
        )
    from textop.onnx_io import file_format

    if file_format(path) == "textop-residual-1":
        return ResidualDriver(path)
    if file_format(path) == "textop-wbt-1":
        return ExportedWbtDriver(path)
    return PolicyDriver(OnnxPolicy(path))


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


def eval_env_config(policy: OnnxPolicy | None, num_envs: int, dr: bool, longest_s: float,
                    **terminations) -> EnvConfig:  # fmt: skip
    """The env around an exported tracker (``policy``) or, with None, around another controller."""
    cfg = EnvConfig(num_envs=num_envs)
    if policy is not None:
        cfg.obs = dataclasses.replace(cfg.obs, noise=False, future_steps=policy.future_steps, anchor_body=policy.anchor,
                                      privileged_actor=policy.privileged)  # fmt: skip
    else:
        cfg.obs = dataclasses.replace(cfg.obs, noise=False)
    cfg.reset = ResetConfig(0.0, 0.0, 0.0, 0.0, (0.0,) * 6, 0.0)
    cfg.dr = dataclasses.replace(cfg.dr, enabled=dr, push=dr)
    cfg.terminations = dataclasses.replace(cfg.terminations, episode_s=longest_s + 1.0, **terminations)
    return cfg


def run_policy(policy, motions: list[tuple[str, Motion]], dr: bool = False, seed: int = 0, **terminations):
    """Roll out every clip; returns per-clip (name, pol_pos, ref_pos, fell), each clip's executed qpos, the library.

    ``policy``: an OnnxPolicy (tracker) or a driver (PolicyDriver, HybridDriver). ``terminations`` override
    TerminationConfig fields (e.g. ``ee_height=False`` for relaxed checks).
    """
    driver = PolicyDriver(policy) if isinstance(policy, OnnxPolicy) else policy
    lib = MotionLibrary(motions)
    n = lib.num_clips
    onnx = driver.policy if isinstance(driver, PolicyDriver) else None
    cfg = eval_env_config(onnx, n, dr, float(lib.clip_length.max() / lib.fps), **terminations)
    if isinstance(driver, ActorDriver):
        cfg = dataclasses.replace(cfg, base=driver.env_base,
                                  obs=dataclasses.replace(cfg.obs, future_steps=driver.future_steps))  # fmt: skip
    env = TrackingEnv(cfg, lib, seed=seed)
    try:
        env.auto_reset = False
        ids = np.arange(n)
        env.reset(ids, clip=ids, frame=np.zeros(n, dtype=np.int64))
        obs = env.observe()
        driver.reset(env)
        pol = [[env.sim.xpos[i].copy()] for i in ids]
        ref = [[lib.body_pos[lib.clip_start[i]].astype(np.float64)] for i in ids]
        qpos = [[env.sim.qpos[i].copy()] for i in ids]
        active = np.ones(n, dtype=bool)
        fell = np.zeros(n, dtype=bool)
        for _ in range(int(lib.clip_length.max()) - 1):
            obs, _, done, extras = driver.step(env, obs)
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


def evaluate(policy: str | os.PathLike | None = None, motions=None, dr: bool = False, window_s: float | None = None,
             video: str | None = None, seed: int = 0, stand_s: float | None = None,
             controller: str = "tracker", clips: list[tuple[str, Motion]] | None = None,
             hybrid=None) -> dict:  # fmt: skip
    """Report dict: per clip and overall Succ, g-MPJPE, MPJPE, E_acc, E_vel (mm), falls, for one controller
    (``tracker``: the ONNX ``policy``, None = bundled; ``hybrid``, with ``hybrid`` its HybridConfig). ``clips``:
    motions in memory (e.g. generated streams), evaluated whole after the files' windows."""
    driver = make_driver(controller, policy, hybrid)
    extra = list(clips or [])
    clips = []
    if motions:
        clips += [(name, m) for name, m, _ in read_motion_paths(motions)]
    clips = (windows(clips, window_s) if window_s else clips) + extra
    if stand_s:  # never windowed: standing the whole time under pushes is the check
        clips.append((f"stand_{stand_s:g}s", standing_motion(stand_s)))
    if not clips:
        raise ValueError("no motions to evaluate")
    path = getattr(driver, "path", None)  # the ONNX file a tracker driver runs; None for the hybrid and wbt
    label = path.name if path else f"the {driver.name} controller"
    log.info("evaluating %s on %d clip(s), DR %s", label, len(clips), "on" if dr else "off")
    results, qpos, lib = run_policy(driver, clips, dr=dr, seed=seed)
    per_clip = {}
    for name, p, r, fell in results:
        per_clip[name] = M.clip_metrics(p, r, fell)
    report = {"controller": controller, "policy": str(path or ""), "dr": dr, "seed": seed,
              "window_s": window_s,
              "overall": M.summarize(list(per_clip.values())), "per_clip": per_clip}  # fmt: skip
    if video:
        from textop.motion.render import render_motion

        render_motion(executed_motion(qpos[0], lib.fps), video, ghost=clips[0][1].slice(0, len(qpos[0])))
        report["video"] = str(video)
    return report

"""Small synthetic references and envs for the tracker tests (fast: a few envs, short clips)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from textop.geometry import quat_from_euler
from textop.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT


def moving_motion(frames: int = 120, fps: float = 50.0) -> Motion:
    """Walk-like reference inside the soft joint limits: forward drift, slow turn, swinging joints."""
    t = np.arange(frames) / fps
    yaw = 0.3 * t + 0.5
    root_pos = np.stack([0.4 * t, 0.1 * np.sin(t), DEFAULT_ROOT_HEIGHT + 0.01 * np.sin(3 * t)], axis=-1)
    root_quat = quat_from_euler(0.02 * np.sin(2 * t), 0.03 * np.cos(2 * t), yaw)
    dof = np.tile(DEFAULT_DOF_POS, (frames, 1))
    dof[:, 0] += 0.2 * np.sin(4 * t)
    dof[:, 6] -= 0.2 * np.sin(4 * t)
    dof[:, 3] += 0.1 * (1 + np.sin(4 * t))
    dof[:, 15] += 0.3 * np.sin(2 * t)
    return Motion(fps=fps, root_pos=root_pos, root_quat=root_quat, dof_pos=dof, source="synthetic")


@pytest.fixture(scope="session")
def library():
    from textop.tracker.motion_lib import MotionLibrary

    return MotionLibrary([("moving", moving_motion()), ("short", moving_motion(60))])


def exact_config(num_envs: int = 3):
    """Env config with no reset noise, no DR, no observation noise: the robot starts on its reference."""
    from textop.tracker.config import EnvConfig, ResetConfig

    cfg = EnvConfig(num_envs=num_envs)
    cfg.reset = ResetConfig(0.0, 0.0, 0.0, 0.0, (0.0,) * 6, 0.0)
    cfg.dr = dataclasses.replace(cfg.dr, enabled=False)
    cfg.obs = dataclasses.replace(cfg.obs, noise=False)
    cfg.sim = dataclasses.replace(cfg.sim, nthread=1)
    return cfg


@pytest.fixture()
def make_env(library):
    """Factory: exact env with ``n`` envs; keyword overrides go to the termination config."""
    from textop.tracker.env import TrackingEnv

    made = []

    def make(n: int = 3, dr: bool = False, arm_feedforward: float = 0.0, body_feedforward: float = 0.0, **terminations):
        cfg = exact_config(n)
        cfg.arm_feedforward, cfg.body_feedforward = arm_feedforward, body_feedforward
        cfg.dr = dataclasses.replace(cfg.dr, enabled=dr)
        cfg.terminations = dataclasses.replace(cfg.terminations, **terminations)
        env = TrackingEnv(cfg, library, seed=2)
        made.append(env)
        return env

    yield make
    for env in made:
        env.close()


@pytest.fixture()
def exact_env(library):
    from textop.tracker.env import TrackingEnv

    env = TrackingEnv(exact_config(), library, seed=1)
    env.reset(np.arange(3), clip=np.array([0, 0, 1]), frame=np.array([0, 40, 10]))
    env.observe()
    yield env
    env.close()


@pytest.fixture(scope="session")
def motion_dir(tmp_path_factory):
    """The two synthetic clips saved as textop npz files."""
    from textop.motion import save_motion

    d = tmp_path_factory.mktemp("motions")
    save_motion(moving_motion(), d / "moving.npz")
    save_motion(moving_motion(60), d / "short.npz")
    return d

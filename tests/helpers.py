"""Small synthetic motions and a stand-in text encoder for tests (no data files or MiniLM needed)."""

from __future__ import annotations

import zlib

import numpy as np

from textop.geometry import quat_from_euler
from textop.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, joint_limits
from textop.text.base import TextEncoder


class StableHashEncoder(TextEncoder):
    """Per-text random embeddings of the model's text width, the same in every process (crc32 seeds; str hashes are
    not), so fits and samples repeat."""

    name, dim = "test-hash", 384

    def _embed(self, texts):
        return np.stack([np.random.default_rng(zlib.crc32(t.encode())).standard_normal(384) for t in texts])


def synthetic_motion(frames: int = 120, fps: float = 50.0, seed: int = 0, turn: float = 1.0, labels=()) -> Motion:
    """A smooth, valid motion: root walks a curve while turning, joints oscillate inside their limits."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / fps
    yaw = turn * t + 0.3
    roll = 0.05 * np.sin(2 * t)
    pitch = 0.08 * np.sin(3 * t + 0.5)
    pos = np.stack(
        [
            0.8 * t * np.cos(0.2 * t),
            0.8 * t * np.sin(0.2 * t) + 1.0,
            DEFAULT_ROOT_HEIGHT + 0.02 * np.sin(5 * t),
        ],
        1,
    )
    lim = joint_limits(soft=True)
    amp = 0.2 * (lim[:, 1] - lim[:, 0]) / 2
    phase = rng.uniform(0, 2 * np.pi, 29)
    dof = np.clip(DEFAULT_DOF_POS + amp * np.sin(2 * np.pi * 0.7 * t[:, None] + phase), lim[:, 0], lim[:, 1])
    return Motion(
        fps=fps,
        root_pos=pos,
        root_quat=quat_from_euler(roll, pitch, yaw),
        dof_pos=dof,
        labels=list(labels),
        source=f"synthetic-{seed}",
    )

"""'Settle' clips: the G1 default pose easing into a real still standing moment of the corpus.

The runtime starts the robot, and the generator its stream, in the G1 default pose (knees bent, arms
out), a pose no one in the corpus stands in; without such clips the model's 'stand' from there is
arbitrary (an earlier model raised the right hand within 3 s). Each clip holds the default pose, eases into
the stillest standing moment of one corpus clip (cosine blend of joints, root height, roll and pitch; the
yaw and xy are that moment's) and continues with the real frames that follow."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from textop.geometry import quat_from_euler, quat_to_euler
from textop.motion.contacts import compute_contacts
from textop.motion.features import motion_to_features
from textop.motion.motion import Motion, MotionError
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT


@dataclass
class SettleConfig:
    count: int = 30  # clips, each from a different corpus clip
    hold_frames: int = 25  # the default pose held still
    blend_frames: int = 50  # eased into the standing frame
    after_frames: int = 75  # real standing that follows
    text: str = "stand"
    stillness_window: int = 25  # frames over which a moment's feature change is averaged


def still_moments(clips: Sequence[Motion], cfg: SettleConfig) -> list[tuple[float, int, int]]:
    """(mean normalised feature change, clip index, frame) of the stillest moment of each ``text`` span
    that does not open its clip (a clip's first frames are often a T-pose or a calibration), stillest first."""
    feats = [motion_to_features(m)[0] for m in clips]
    scale = np.concatenate(feats).std(0) + 1e-6
    kernel = np.ones(cfg.stillness_window) / cfg.stillness_window
    found = []
    for ci, (m, f) in enumerate(zip(clips, feats, strict=True)):
        for s, e, t in m.labels:
            if t != cfg.text or s == 0 or e - s < cfg.after_frames + 2:
                continue
            change = np.abs(np.diff(f[s:e], axis=0) / scale).mean(1)
            energy = np.convolve(change, kernel, mode="valid")[: e - s - cfg.after_frames]
            if len(energy):
                i = int(np.argmin(energy))
                found.append((float(energy[i]), ci, s + i))
    return sorted(found)


def settle_clip(tail: Motion, cfg: SettleConfig) -> Motion:
    """The default pose, held then eased into ``tail``'s first frame, followed by ``tail``."""
    roll, pitch, yaw = quat_to_euler(tail.root_quat[0])
    w = np.r_[
        np.zeros(cfg.hold_frames), 0.5 - 0.5 * np.cos(np.pi * np.arange(1, cfg.blend_frames + 1) / cfg.blend_frames)
    ]
    k = len(w)
    dof = DEFAULT_DOF_POS + w[:, None] * (tail.dof_pos[0] - DEFAULT_DOF_POS)
    pos = np.tile(tail.root_pos[0], (k, 1))
    pos[:, 2] = DEFAULT_ROOT_HEIGHT + w * (tail.root_pos[0, 2] - DEFAULT_ROOT_HEIGHT)
    quat = quat_from_euler(w * roll, w * pitch, np.full(k, yaw))
    root_pos, root_quat = np.r_[pos, tail.root_pos], np.r_[quat, tail.root_quat]
    dof_pos = np.r_[dof, tail.dof_pos]
    return Motion(tail.fps, root_pos, root_quat, dof_pos, compute_contacts(root_pos, root_quat, dof_pos),
                  labels=[(0, len(root_pos), cfg.text)], source=f"settle:{tail.source}")  # fmt: skip


def settle_clips(clips: Sequence[Motion], cfg: SettleConfig | None = None) -> list[Motion]:
    """Up to ``cfg.count`` settle clips from the stillest standing moments, one per corpus clip."""
    cfg = cfg or SettleConfig()
    bad = sorted({m.fps for m in clips if abs(m.fps - 50.0) > 1e-6})
    if bad:
        raise MotionError(f"settle clips need 50 Hz motions, got {bad} Hz")
    out, used = [], set()
    for _, ci, f0 in still_moments(clips, cfg):
        if ci in used:
            continue
        used.add(ci)
        out.append(settle_clip(clips[ci].slice(f0, f0 + cfg.after_frames), cfg))
        if len(out) >= cfg.count:
            break
    if not out:
        raise MotionError(f"no {cfg.text!r} span of >= {cfg.after_frames + 2} frames after a clip's start")
    return out

"""Resampling to the internal 50 Hz: linear for positions and joints, slerp for the root rotation."""

from __future__ import annotations

import numpy as np

from textop.geometry import slerp
from textop.motion.motion import Motion

TARGET_FPS = 50.0


def resample_times(num_frames: int, fps_in: float, fps_out: float) -> np.ndarray:
    """Output sample times (s): every 1/fps_out from 0 up to and including the last input frame."""
    duration = (num_frames - 1) / fps_in
    n_out = int(np.floor(duration * fps_out + 1e-6)) + 1
    return np.arange(n_out) / fps_out


def resample(motion: Motion, fps_out: float = TARGET_FPS, recompute_contacts: bool = True) -> Motion:
    if abs(motion.fps - fps_out) < 1e-9:
        return motion
    times = resample_times(motion.num_frames, motion.fps, fps_out)
    x = times * motion.fps  # fractional input frame index
    i0 = np.clip(np.floor(x).astype(np.int64), 0, motion.num_frames - 2)
    w = (x - i0)[:, None]
    lerp = lambda a: (1 - w) * a[i0] + w * a[i0 + 1]  # noqa: E731
    scale = fps_out / motion.fps
    n_out = len(times)
    labels = []
    for s, e, t in motion.labels:
        s2, e2 = int(round(s * scale)), min(n_out, int(round(e * scale)))
        if e2 > s2:
            labels.append((s2, e2, t))
    contacts = None if recompute_contacts else np.round(lerp(motion.contacts))
    return Motion(
        fps=fps_out,
        root_pos=lerp(motion.root_pos),
        root_quat=slerp(motion.root_quat[i0], motion.root_quat[i0 + 1], w[:, 0]),
        dof_pos=lerp(motion.dof_pos),
        contacts=contacts,
        labels=labels,
        source=motion.source,
    )

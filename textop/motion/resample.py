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


def interp_index(num_frames: int, fps_in: float, fps_out: float) -> tuple[np.ndarray, np.ndarray]:
    """For each output time of ``resample_times``: the input frame before it and the weight of the next."""
    x = resample_times(num_frames, fps_in, fps_out) * fps_in  # fractional input frame index
    i0 = np.clip(np.floor(x).astype(np.int64), 0, max(num_frames - 2, 0))
    return i0, np.clip(x - i0, 0.0, 1.0)


def lerp_at(x: np.ndarray, i0: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(T, ...) array interpolated along its first axis at the ``interp_index`` frames and weights."""
    w = w.reshape(-1, *([1] * (x.ndim - 1)))
    return (1 - w) * x[i0] + w * x[np.minimum(i0 + 1, len(x) - 1)]


def lerp_frames(x: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """(T, ...) array linearly resampled along its first axis onto the ``resample_times`` grid."""
    return lerp_at(x, *interp_index(len(x), fps_in, fps_out))


def resample(motion: Motion, fps_out: float = TARGET_FPS, recompute_contacts: bool = True) -> Motion:
    if abs(motion.fps - fps_out) < 1e-9:
        return motion
    i0, w = interp_index(motion.num_frames, motion.fps, fps_out)
    lerp = lambda a: lerp_at(a, i0, w)  # noqa: E731
    scale = fps_out / motion.fps
    n_out = len(i0)
    labels = []
    for s, e, t in motion.labels:
        s2, e2 = int(round(s * scale)), min(n_out, int(round(e * scale)))
        if e2 > s2:
            labels.append((s2, e2, t))
    contacts = None if recompute_contacts else np.round(lerp(motion.contacts))
    return Motion(
        fps=fps_out,
        root_pos=lerp(motion.root_pos),
        root_quat=slerp(motion.root_quat[i0], motion.root_quat[i0 + 1], w),
        dof_pos=lerp(motion.dof_pos),
        contacts=contacts,
        labels=labels,
        source=motion.source,
    )

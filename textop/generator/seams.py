"""Where two primitives meet: the next one's joint angles start where the last one's history left them."""

from __future__ import annotations

import numpy as np

from textop.motion.features import DDOF, DOF


def blend_seam(history: np.ndarray, fut: np.ndarray, frames: int) -> np.ndarray:
    """Joint angles of a new primitive, shifted so that its first frame is where the history's last frame
    and joint velocity put it (q + dq), the shift fading out linearly over ``frames`` frames; dq is kept
    consistent. The decoder's small offset at every primitive start is otherwise a jerk spike every
    8 frames."""
    if frames <= 0:
        return fut
    offset = history[-1, DOF] + history[-1, DDOF] - fut[0, DOF]
    w = np.clip(1.0 - np.arange(len(fut) + 1) / frames, 0.0, 1.0)
    out = fut.copy()
    out[:, DOF] += w[:-1, None] * offset
    out[:, DDOF] += (w[1:] - w[:-1])[:, None] * offset
    return out

"""A speed limit on the reference: the generator walks as fast as its data (~1 m/s); a controller that
walks at most ``max_speed`` would trail such a reference further every second, and then turn where the
reference turned metres earlier. The governor shortens each generated primitive's planar root travel so
its mean speed is at most ``max_speed`` — poses, heights and headings untouched — keeping a running offset
between the generator's frame and the buffer's so consecutive primitives join without a jump.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from textop.motion.motion import Motion


class SpeedGovernor:
    def __init__(self, max_speed: float):
        if not max_speed > 0:
            raise ValueError(f"max_speed must be > 0 m/s, got {max_speed}")
        self.max_speed = float(max_speed)
        self.limited_frames = 0  # frames whose travel was shortened
        self._gen_xy = self._buf_xy = None

    def reset(self, tail: Motion) -> None:
        """The generator restarts from the buffer's ``tail``: both frames coincide there again."""
        self._gen_xy = self._buf_xy = np.asarray(tail.root_pos[-1, :2], dtype=np.float64).copy()

    def __call__(self, motion: Motion) -> Motion:
        """``motion`` (the generator's next frames) with its planar travel limited, placed after the last."""
        if self._gen_xy is None:
            raise RuntimeError("SpeedGovernor: reset(tail) before the first primitive")
        xy = motion.root_pos[:, :2]
        travel = np.linalg.norm(xy[-1] - self._gen_xy)
        scale = min(1.0, self.max_speed * motion.num_frames / motion.fps / travel) if travel > 0 else 1.0
        pos = motion.root_pos.copy()
        pos[:, :2] = self._buf_xy + scale * (xy - self._gen_xy)
        self._gen_xy, self._buf_xy = xy[-1].copy(), pos[-1, :2].copy()
        if scale < 1.0:
            self.limited_frames += motion.num_frames
        return dataclasses.replace(motion, root_pos=pos)

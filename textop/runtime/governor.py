"""A speed limit on the reference: the generator walks as fast as its data (~1 m/s); a controller that
walks at most ``max_speed`` would trail such a reference further every second, and then turn where the
reference turned metres earlier. The governor shortens each generated primitive's planar root travel so
its mean speed is at most ``max_speed`` — poses, heights and headings untouched — keeping a running offset
between the generator's frame and the buffer's so consecutive primitives join without a jump.

A controller's ``SpeedEnvelope`` makes the limit depend on the direction of travel relative to the heading:
the walking prior walks forward at 0.55 m/s but backward at ~0.3 and sideways at ~0.2, and a reference
capped at 0.55 in every direction left it 1.2 m behind after a 5-s backward walk.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from textop.control.envelope import SpeedEnvelope
from textop.geometry import quat_yaw
from textop.motion.motion import Motion


class SpeedGovernor:
    def __init__(self, max_speed: float, envelope: SpeedEnvelope | None = None):
        """``max_speed`` in every direction, or the ``envelope``'s direction-dependent limit (then
        ``max_speed`` is its forward speed)."""
        if not max_speed > 0:
            raise ValueError(f"max_speed must be > 0 m/s, got {max_speed}")
        self.max_speed = float(max_speed)
        self.envelope = envelope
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
        step = xy[-1] - self._gen_xy
        travel = np.linalg.norm(step)
        limit = self.max_speed
        if self.envelope is not None and travel > 0:
            heading = float(quat_yaw(motion.root_quat[motion.num_frames // 2]))
            limit = self.envelope.limit(np.arctan2(step[1], step[0]) - heading)
        scale = min(1.0, limit * motion.num_frames / motion.fps / travel) if travel > 0 else 1.0
        pos = motion.root_pos.copy()
        pos[:, :2] = self._buf_xy + scale * (xy - self._gen_xy)
        self._gen_xy, self._buf_xy = xy[-1].copy(), pos[-1, :2].copy()
        if scale < 1.0:
            self.limited_frames += motion.num_frames
        return dataclasses.replace(motion, root_pos=pos)

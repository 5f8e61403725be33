"""The G1's knees-bent stand as a motion: where the runtime's buffer starts (the robot stands there) and what the
streaming generator's first history is. One definition below both (the generator may not import the deploy layer,
the runtime may not import the generator's internals for it)."""

from __future__ import annotations

import numpy as np

from textop.motion.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT


def default_pose_motion(frames: int = 3, height: float | None = None) -> Motion:
    """The knees-bent standing pose held still, at the origin facing +x."""
    h = DEFAULT_ROOT_HEIGHT if height is None else height
    return Motion(
        fps=50.0,
        root_pos=np.tile([0.0, 0.0, h], (frames, 1)),
        root_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        dof_pos=np.tile(DEFAULT_DOF_POS, (frames, 1)),
        contacts=np.ones((frames, 2)),
        source="default_pose",
    )

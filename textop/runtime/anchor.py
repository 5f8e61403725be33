"""The reference re-anchored to the robot each time a new command starts executing.

A controller that trails its reference (the walking prior walks backwards at ~0.3 m/s behind a 0.55 m/s
reference) builds up a gap; without this, a following "stand" or gesture walked the robot on 0.5-1.5 m to
close it. At the first frame of each new command the reference's planar position is shifted onto the robot's,
and that shift holds for the whole command (heights, poses, headings and the window's own velocities untouched).
So a stationary command stops the robot where it is, and every new command starts from where the robot is, not
from where the reference got to. The heading is not re-anchored: then each command forgave the slow turn of a
standing robot on its feet, which grew until it fell (6 falls in 3 benchmark runs, HYBRID_CARD.md).

Needs the robot's position (simulation): a real robot without odometry passes ``root_pos=None`` and the
reference is left as it is (its controllers then follow velocities, not positions, and build no gap).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from textop.robot.state import ReferenceWindow, RobotState


class ReferenceAnchor:
    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """No shift until the next command starts (the robot and the reference start together)."""
        self.seq: int | None = None
        self.shift = np.zeros(2)  # added to the reference's planar position

    def __call__(self, ref: ReferenceWindow, state: RobotState) -> ReferenceWindow:
        seq = ref.seqs[0] if ref.seqs else None
        if seq != self.seq and state.root_pos is not None:
            self.seq = seq
            self.shift = np.asarray(state.root_pos[:2], dtype=np.float64) - ref.root_pos[0, :2]
        if not self.shift.any():
            return ref
        pos = ref.root_pos.copy()
        pos[:, :2] += self.shift
        return dataclasses.replace(ref, root_pos=pos)

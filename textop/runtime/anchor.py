"""The reference re-anchored to the robot each time a new command starts executing.

A controller that trails its reference (the walking prior walks backwards at ~0.3 m/s behind a 0.55 m/s
reference) builds up a gap; without this, a following "stand" or gesture walked the robot on 0.5-1.5 m to
close it. At the first frame of each new command the reference's planar position and heading are mapped onto
the robot's, and that rigid planar transform (a yaw rotation and a shift; heights, poses and the window's own
velocities untouched) holds for the whole command. So a stationary command stops the robot where it is, and
every new command starts from where the robot is, not from where the reference got to.

Needs the robot's position (simulation): a real robot without odometry passes ``root_pos=None`` and the
reference is left as it is (its controllers then follow velocities, not positions, and build no gap).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from textop.geometry import quat_mul, quat_yaw, rotate_z, wrap_angle, yaw_quat
from textop.robot.state import ReferenceWindow, RobotState


class ReferenceAnchor:
    def __init__(self, turn: bool = False) -> None:
        """``turn``: map the heading too (else the position only)."""
        self.turn = turn
        self.reset()

    def reset(self) -> None:
        """Identity until the next command starts (the robot and the reference start together)."""
        self.seq: int | None = None
        self.yaw = 0.0
        self.origin = np.zeros(2)  # reference xy mapped onto ...
        self.target = np.zeros(2)  # ... this robot xy

    def __call__(self, ref: ReferenceWindow, state: RobotState) -> ReferenceWindow:
        seq = ref.seqs[0] if ref.seqs else None
        if seq != self.seq and state.root_pos is not None:
            self.seq = seq
            if self.turn:
                self.yaw = float(wrap_angle(quat_yaw(state.base_quat) - quat_yaw(ref.root_quat[0])))
            self.origin = np.asarray(ref.root_pos[0, :2], dtype=np.float64).copy()
            self.target = np.asarray(state.root_pos[:2], dtype=np.float64).copy()
        return self.apply(ref)

    def apply(self, ref: ReferenceWindow) -> ReferenceWindow:
        if self.yaw == 0.0 and not (self.origin - self.target).any():
            return ref
        pos = ref.root_pos.copy()
        flat = np.concatenate([pos[:, :2] - self.origin, np.zeros((len(pos), 1))], axis=-1)
        pos[:, :2] = rotate_z(np.full(len(pos), self.yaw), flat)[:, :2] + self.target
        quat = quat_mul(np.broadcast_to(yaw_quat(np.float64(self.yaw)), ref.root_quat.shape), ref.root_quat)
        return dataclasses.replace(ref, root_pos=pos, root_quat=quat)

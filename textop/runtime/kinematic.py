"""Kinematic preview: the robot shown exactly on its reference, no physics and no tracker.

What `textop demo` falls back to while no tracker policy is available (and `--physics off` asks for):
the text -> generator -> buffer path runs for real and the page shows the generated motion, but nothing
checks that a physical G1 could follow it. Never used with a real robot.
"""

from __future__ import annotations

import numpy as np

from textop.robot import DAMPING, STIFFNESS
from textop.robot.state import JointCommand, ReferenceWindow, RobotState


class ReferenceFollower:
    """Controller of the preview: the current reference frame's joints as targets."""

    window = 2

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        pass

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        return JointCommand(q=ref.dof_pos[0].copy(), kp=STIFFNESS.copy(), kd=DAMPING.copy())


class KinematicBackend:
    """A RobotBackend whose state is the reference: joints from the last command, root pose from ``pose()``."""

    def __init__(self, pose, fps: float = 50.0):
        self.pose = pose  # () -> (root_pos, root_quat, dof_pos, ...) of the current reference frame
        self.dt = 1.0 / fps
        self.time = 0.0
        self._q = None
        self._prev_q = None
        self.damped = False

    def start(self) -> None:
        pass

    def read_state(self) -> RobotState:
        root_pos, root_quat, dof = self.pose()[:3]
        q = dof if self._q is None else self._q
        dq = np.zeros(29) if self._prev_q is None else (q - self._prev_q) / self.dt
        return RobotState(
            time=self.time, dof_pos=q.copy(), dof_vel=dq, base_quat=np.array(root_quat),
            base_ang_vel=np.zeros(3), root_pos=np.array(root_pos), root_lin_vel=np.zeros(3),
        )  # fmt: skip

    def send(self, command: JointCommand) -> None:
        if not self.damped:
            self._prev_q, self._q = self._q, np.asarray(command.q, dtype=np.float64).copy()

    def advance(self, dt: float) -> None:
        self.time += dt

    def damp(self) -> None:
        self.damped = True  # the preview freezes, as a damped robot would stop following

    def close(self) -> None:
        pass

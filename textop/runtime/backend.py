"""The contract between the control loop and a robot: simulated MuJoCo, the real G1 over DDS, or the
sim bridge (MuJoCo speaking the G1's DDS messages). Joint arrays are in textop.robot.JOINT_NAMES order."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


@dataclass
class RobotState:
    """One state sample. Base pose/velocity are what the robot can know (IMU); sim backends may fill
    ``root_pos``/``root_lin_vel`` (world) too, real ones leave them None."""

    time: float  # s, monotonic clock of the backend
    dof_pos: np.ndarray  # (29,) rad
    dof_vel: np.ndarray  # (29,) rad/s
    base_quat: np.ndarray  # (4,) wxyz, pelvis orientation in the world (IMU)
    base_ang_vel: np.ndarray  # (3,) rad/s, pelvis frame (gyro)
    dof_torque: np.ndarray | None = None  # (29,) N m, estimated
    base_acc: np.ndarray | None = None  # (3,) m/s^2, pelvis frame (accelerometer)
    root_pos: np.ndarray | None = None  # (3,) m, world (sim only)
    root_lin_vel: np.ndarray | None = None  # (3,) m/s, world (sim only)
    extra: dict = field(default_factory=dict)


@dataclass
class JointCommand:
    """PD targets per joint: tau = kp (q_target - q) + kd (dq_target - dq) + tau_ff."""

    q: np.ndarray  # (29,)
    kp: np.ndarray  # (29,)
    kd: np.ndarray  # (29,)
    dq: np.ndarray | None = None
    tau_ff: np.ndarray | None = None


class RobotBackend(Protocol):
    """What the control loop needs from a robot."""

    def start(self) -> None: ...

    def read_state(self) -> RobotState | None:
        """Latest state, or None if none arrived yet."""
        ...

    def send(self, command: JointCommand) -> None: ...

    def damp(self) -> None:
        """Safe passive mode: zero stiffness, damping only (e-stop, faults)."""
        ...

    def close(self) -> None: ...

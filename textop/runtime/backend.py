"""The contract between the control loop and a robot: simulated MuJoCo, the real G1 over DDS, or the
sim bridge (MuJoCo speaking the G1's DDS messages). Joint arrays are in textop.robot.JOINT_NAMES order."""

from __future__ import annotations

from typing import Protocol

from textop.robot.state import JointCommand, RobotState

__all__ = ["JointCommand", "RobotBackend", "RobotState"]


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

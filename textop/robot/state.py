"""The hand-off types between a robot and whatever controls it, and the reference window a controller
follows. Owned here, below the runtime and the tracker, so both speak the same types.

Conventions: joint arrays in ``JOINT_NAMES`` order, quaternions wxyz, SI units, world z up.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np


@dataclass
class RobotState:
    """One state sample. Base orientation/gyro are what any robot knows (IMU); simulators fill
    ``root_pos``/``root_lin_vel`` (world) too, a real robot leaves them None."""

    time: float  # s, the backend's clock
    dof_pos: np.ndarray  # (29,) rad
    dof_vel: np.ndarray  # (29,) rad/s
    base_quat: np.ndarray  # (4,) wxyz, pelvis orientation in the world
    base_ang_vel: np.ndarray  # (3,) rad/s, pelvis frame (gyro; MuJoCo free-joint qvel[3:6])
    dof_torque: np.ndarray | None = None  # (29,) N m, estimated
    base_acc: np.ndarray | None = None  # (3,) m/s^2, pelvis frame (accelerometer)
    root_pos: np.ndarray | None = None  # (3,) m, world (sim only)
    root_lin_vel: np.ndarray | None = None  # (3,) m/s, world (sim only)
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_mujoco(cls, qpos: np.ndarray, qvel: np.ndarray, time: float = 0.0) -> RobotState:
        """From a free-joint G1 qpos (root xyz, wxyz, 29 joints) and qvel (world lin, body ang, 29)."""
        qpos, qvel = np.asarray(qpos, dtype=np.float64), np.asarray(qvel, dtype=np.float64)
        return cls(time=time, dof_pos=qpos[7:36].copy(), dof_vel=qvel[6:35].copy(), base_quat=qpos[3:7].copy(),
                   base_ang_vel=qvel[3:6].copy(), root_pos=qpos[:3].copy(), root_lin_vel=qvel[:3].copy())  # fmt: skip


@dataclass
class JointCommand:
    """PD targets per joint: tau = kp (q_target - q) + kd (dq_target - dq) + tau_ff."""

    q: np.ndarray  # (29,)
    kp: np.ndarray  # (29,)
    kd: np.ndarray  # (29,)
    dq: np.ndarray | None = None
    tau_ff: np.ndarray | None = None


@dataclass
class ReferenceWindow:
    """Reference frames [current, current + n) at the controller's rate: what a controller observes
    this tick. The runtime's buffer adds where the frames came from (texts, seqs, synthetic)."""

    root_pos: np.ndarray  # (n, 3) world
    root_quat: np.ndarray  # (n, 4) wxyz world
    dof_pos: np.ndarray  # (n, 29)
    dof_vel: np.ndarray  # (n, 29) rad/s, central differences
    index: int = 0  # absolute frame index of the current frame
    texts: list[str] = field(default_factory=list)
    seqs: list[int] = field(default_factory=list)  # command sequence number per frame (-1: none)
    synthetic: np.ndarray | None = None  # (n,) bool: made by the buffer on underrun

    def __len__(self) -> int:
        return len(self.dof_pos)

    def first(self, k: int) -> ReferenceWindow:
        """The window's first ``k`` frames (itself when it has no more): what a controller that reads k frames sees."""
        if len(self) <= k:
            return self
        return dataclasses.replace(self, root_pos=self.root_pos[:k], root_quat=self.root_quat[:k],
                                   dof_pos=self.dof_pos[:k], dof_vel=self.dof_vel[:k])  # fmt: skip


def window_from_motion(motion, frame: int, steps: int = 5) -> ReferenceWindow:
    """Frames ``frame..frame+steps-1`` of a Motion (last frame held), joint velocities by central
    differences as in the tracker's motion library."""
    from textop.geometry import quat_normalize

    n = motion.num_frames
    idx = np.clip(np.arange(frame, frame + steps), 0, n - 1)
    lo, hi = np.clip(idx - 1, 0, n - 1), np.clip(idx + 1, 0, n - 1)
    span = np.maximum(hi - lo, 1)[:, None] / motion.fps
    vel = (motion.dof_pos[hi] - motion.dof_pos[lo]) / span
    return ReferenceWindow(motion.root_pos[idx], quat_normalize(motion.root_quat[idx]), motion.dof_pos[idx], vel,
                           index=int(frame))  # fmt: skip

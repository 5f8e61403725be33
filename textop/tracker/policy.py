"""Policy runner for deployment/runtime: reference window + robot state -> joint position targets.

Builds the actor observation with the same term functions as the training env (so sim and deploy
cannot drift apart), runs the exported ONNX file, and keeps the last action. The anchor of the
exported policies is the pelvis (the root), so a reference window needs no forward kinematics:
root pose and joints of the next ``future_steps`` frames are enough.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from textop.tracker import terms as T


@dataclass
class ReferenceWindow:
    """Frames t..t+K-1 of the reference (K = the policy's future_steps)."""

    dof_pos: np.ndarray  # (K,29)
    dof_vel: np.ndarray  # (K,29)
    anchor_pos: np.ndarray  # (K,3) world
    anchor_quat: np.ndarray  # (K,4) wxyz world


@dataclass
class RobotState:
    root_pos: np.ndarray  # (3,) world (odometry)
    root_quat: np.ndarray  # (4,) wxyz world (IMU)
    root_lin_vel_w: np.ndarray  # (3,) world
    root_ang_vel_b: np.ndarray  # (3,) pelvis frame (gyro; MuJoCo free-joint qvel[3:6])
    dof_pos: np.ndarray  # (29,)
    dof_vel: np.ndarray  # (29,)

    @classmethod
    def from_mujoco(cls, qpos: np.ndarray, qvel: np.ndarray) -> RobotState:
        return cls(qpos[:3], qpos[3:7], qvel[:3], qvel[3:6], qpos[7:], qvel[6:])


def window_from_motion(motion, frame: int, steps: int = 5) -> ReferenceWindow:
    """Reference window at ``frame`` of a Motion (last frame held), joint velocities by central
    differences as in the training library."""
    from textop.geometry import quat_normalize

    n = motion.num_frames
    idx = np.clip(np.arange(frame, frame + steps), 0, n - 1)
    lo, hi = np.clip(idx - 1, 0, n - 1), np.clip(idx + 1, 0, n - 1)
    span = np.maximum(hi - lo, 1)[:, None] / motion.fps
    vel = (motion.dof_pos[hi] - motion.dof_pos[lo]) / span
    return ReferenceWindow(motion.dof_pos[idx], vel, motion.root_pos[idx], quat_normalize(motion.root_quat[idx]))


def actor_observation(ref: ReferenceWindow, robot: RobotState, last_action: np.ndarray,
                      default_dof_pos: np.ndarray) -> np.ndarray:  # fmt: skip
    """The 431-d observation of one robot, in obs_layout order (no noise)."""
    from textop.geometry import quat_rotate

    q = robot.root_quat[None]
    parts = [
        T.obs_ref_joints(ref.dof_pos[None], ref.dof_vel[None]),
        T.obs_ref_anchor_pos_b(robot.root_pos[None], q, ref.anchor_pos[None]),
        T.obs_ref_anchor_ori_b(q, ref.anchor_quat[None]),
        T.obs_projected_gravity(q),
        T.obs_base_velocity(q, robot.root_lin_vel_w[None], quat_rotate(q, robot.root_ang_vel_b[None])),
        T.obs_joint_state(robot.dof_pos[None], robot.dof_vel[None], default_dof_pos[None]),
        last_action[None],
    ]
    return np.concatenate(parts, axis=-1)[0]


class TrackerPolicy:
    """ONNX tracker at 50 Hz: ``targets = policy.step(reference_window, robot_state)``."""

    def __init__(self, path: str | os.PathLike, threads: int = 1):
        from textop.tracker.evaluate import OnnxPolicy

        self.onnx = OnnxPolicy(path, threads=threads)
        meta = self.onnx.meta
        if self.onnx.privileged:
            raise ValueError(f"{path} is a privileged (data-filtering) policy; it cannot run on a robot")
        if meta.get("anchor_body_name") != "pelvis":
            raise ValueError(f"{path}: runner supports pelvis-anchored policies, got {meta.get('anchor_body_name')}")
        self.future_steps = self.onnx.future_steps
        self.default_dof_pos = np.array([float(v) for v in meta["default_joint_pos"].split(",")])
        self.action_scale = np.array([float(v) for v in meta["action_scale"].split(",")])
        self.stiffness = np.array([float(v) for v in meta["joint_stiffness"].split(",")])
        self.damping = np.array([float(v) for v in meta["joint_damping"].split(",")])
        self.dt = float(meta.get("policy_dt", 0.02))
        self.reset()

    def reset(self) -> None:
        self.last_action = np.zeros(29)

    def observation(self, ref: ReferenceWindow, robot: RobotState) -> np.ndarray:
        if len(ref.dof_pos) != self.future_steps:
            raise ValueError(f"reference window has {len(ref.dof_pos)} frames; the policy needs {self.future_steps}")
        return actor_observation(ref, robot, self.last_action, self.default_dof_pos)

    def step(self, ref: ReferenceWindow, robot: RobotState) -> np.ndarray:
        """Joint position targets (29,) in JOINT_NAMES order for the PD controller."""
        action = self.onnx(self.observation(ref, robot)[None])[0].astype(np.float64)
        self.last_action = action
        return self.default_dof_pos + self.action_scale * action

"""The tracker policy runner (deploy side): reference window + robot state -> joint position targets.

Builds the actor observation with the same term functions as the training env (so sim and deploy
cannot drift apart), runs the exported ONNX file, and keeps the last action. The anchor of the
exported policies is the pelvis (the root), so a reference window needs no forward kinematics:
root pose and joints of the next ``future_steps`` frames are enough.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from textop.control import observations as O
from textop.robot import JOINT_NAMES
from textop.robot.state import ReferenceWindow, RobotState, window_from_motion

__all__ = ["OnnxPolicy", "ReferenceWindow", "RobotState", "TrackerPolicy", "actor_observation", "window_from_motion"]


class OnnxPolicy:
    """ONNX Runtime session of an exported tracker + the metadata that configures what runs around it."""

    def __init__(self, path: str | os.PathLike, threads: int = 1):
        from textop.onnx_io import metadata, session

        if not Path(path).is_file():
            raise FileNotFoundError(f"no tracker policy at {path}")
        self.path = Path(path)
        self.session = session(path, threads)
        self.meta = metadata(self.session)
        names = tuple(self.meta.get("joint_names", "").split(","))
        if names != JOINT_NAMES:
            raise ValueError(f"{path}: joint order in the metadata does not match the G1's ({names[:3]}...)")
        self.obs_dim = int(self.meta["observation_dim"])
        self.future_steps = int(self.meta.get("future_steps", 5))
        self.anchor = self.meta.get("anchor_body_name", "pelvis")
        self.privileged = self.meta.get("privileged", "false") == "true"

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.session.run(None, {"obs": np.asarray(obs, dtype=np.float32)})[0]


def actor_observation(ref: ReferenceWindow, robot: RobotState, last_action: np.ndarray,
                      default_dof_pos: np.ndarray) -> np.ndarray:  # fmt: skip
    """The actor observation of one robot (pelvis anchor), from the env's own table (no noise)."""
    from textop.geometry import quat_rotate

    q = robot.base_quat[None]
    inputs = O.ObsInputs(
        ref_dof_pos=ref.dof_pos[None], ref_dof_vel=ref.dof_vel[None], ref_anchor_pos=ref.root_pos[None],
        ref_anchor_quat=ref.root_quat[None], anchor_pos=robot.root_pos[None], anchor_quat=q, root_quat=q,
        root_lin_vel_w=robot.root_lin_vel[None], root_ang_vel_w=quat_rotate(q, robot.base_ang_vel[None]),
        dof_pos=robot.dof_pos[None], dof_vel=robot.dof_vel[None], default_pos=default_dof_pos[None],
        last_action=last_action[None],
    )  # fmt: skip
    return O.observe(O.ACTOR_TERMS, inputs)[0]


class TrackerPolicy:
    """ONNX tracker at 50 Hz: ``targets = policy.step(reference_window, robot_state)``."""

    def __init__(self, path: str | os.PathLike, threads: int = 1):
        from textop.onnx_io import file_format

        self.wbt = None
        if Path(path).is_file() and file_format(path) == "textop-wbt-1":
            # A tracker fine-tuned from the wbt policy deploys in wbt's own format: its deploy-side controller runs it.
            from textop.control.wbt import ExportedWbtController

            self.wbt = ExportedWbtController(path, threads=threads)
            self.future_steps, self.dt = self.wbt.window, 0.02
            self.stiffness, self.damping = self.wbt.kp, self.wbt.kd
            self.reset()
            return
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
        if self.wbt is not None:
            self.wbt.reset(None, None)  # its first tick rebuilds the memory from that tick's state and reference

    def observation(self, ref: ReferenceWindow, robot: RobotState) -> np.ndarray:
        if len(ref.dof_pos) != self.future_steps:
            raise ValueError(f"reference window has {len(ref.dof_pos)} frames; the policy needs {self.future_steps}")
        return actor_observation(ref, robot, self.last_action, self.default_dof_pos)

    def step(self, ref: ReferenceWindow, robot: RobotState) -> np.ndarray:
        """Joint position targets (29,) in JOINT_NAMES order for the PD controller."""
        if self.wbt is not None:
            q = self.wbt.act(robot, ref).q
            self.last_action = self.wbt.action
            return q
        action = self.onnx(self.observation(ref, robot)[None])[0].astype(np.float64)
        self.last_action = action
        return self.default_dof_pos + self.action_scale * action

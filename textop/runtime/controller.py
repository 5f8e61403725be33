"""The tracker at run time: the runtime's robot state and reference window fed to the tracker's
deploy-side runner (textop.tracker.policy), joint targets out with the policy's own PD gains.

A real robot does not measure its base position and linear velocity: the base is then assumed where
the reference says (zero position error) with zero linear velocity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from textop.runtime.backend import JointCommand, RobotState
from textop.runtime.buffer import RefWindow


def bundled_policy_path() -> Path:
    from textop.tracker.evaluate import ASSET_DIR

    return ASSET_DIR / "policy.onnx"


class TrackerController:
    def __init__(self, policy: str | Path | None = None, threads: int = 1):
        from textop.tracker.policy import TrackerPolicy

        path = Path(policy) if policy else bundled_policy_path()
        if not path.exists():
            raise FileNotFoundError(f"no tracker policy at {path}; train one with `textop track train` and export it")
        self.policy = TrackerPolicy(path, threads=threads)
        self.window = self.policy.future_steps

    def reset(self, state: RobotState, ref: RefWindow) -> None:
        self.policy.reset()

    def act(self, state: RobotState, ref: RefWindow) -> JointCommand:
        from textop.tracker.policy import ReferenceWindow
        from textop.tracker.policy import RobotState as PolicyState

        known = state.root_pos is not None
        robot = PolicyState(
            root_pos=state.root_pos if known else ref.root_pos[0],
            root_quat=state.base_quat,
            root_lin_vel_w=state.root_lin_vel if state.root_lin_vel is not None else np.zeros(3),
            root_ang_vel_b=state.base_ang_vel,
            dof_pos=state.dof_pos,
            dof_vel=state.dof_vel,
        )
        window = ReferenceWindow(ref.dof_pos, ref.dof_vel, ref.root_pos, ref.root_quat)
        q = self.policy.step(window, robot)
        return JointCommand(q=q, kp=self.policy.stiffness.copy(), kd=self.policy.damping.copy())

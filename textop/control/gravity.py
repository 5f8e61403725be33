"""Gravity feed-forward for joints a controller drives straight from the reference with PD.

The G1's shoulder gains are low (kp 14-17 N m/rad): an arm held forward needs ~3-4 N m against gravity, so a
plain PD target sags by ~0.2 rad, and a raised hand reached half the reference's height (session 21,
bench/robot.py: held wrists 0.16 m below the reference's). The torque that holds the measured pose still is the
gravity term of the rigid-body dynamics at zero velocity, which MuJoCo computes for the G1 model in ~20 us.
"""

from __future__ import annotations

import mujoco
import numpy as np

from textop.robot import JOINT_NAMES, load_model
from textop.robot.state import RobotState


class GravityFeedForward:
    """``torques(state)``: (29,) N m holding the measured pose against gravity on the ``joints`` mask, 0 elsewhere."""

    def __init__(self, joints: np.ndarray):
        self.model = load_model()
        self.data = mujoco.MjData(self.model)
        self.mask = np.asarray(joints, dtype=bool)
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in JOINT_NAMES])
        self._vadr = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in JOINT_NAMES])

    def torques(self, state: RobotState) -> np.ndarray:
        d = self.data
        d.qpos[:3] = 0.0  # the base position does not enter the gravity term; its orientation does
        d.qpos[3:7] = state.base_quat
        d.qpos[self._qadr] = state.dof_pos
        d.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        mujoco.mj_comVel(self.model, d)
        mujoco.mj_rne(self.model, d, 0, d.qfrc_bias)  # at zero velocity and acceleration: gravity alone
        return np.where(self.mask, d.qfrc_bias[self._vadr], 0.0)

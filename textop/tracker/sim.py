"""Batched G1 physics on C MuJoCo: N envs stepped by ``mujoco.rollout`` in a C thread pool.

One ``rollout`` call advances every env by ``decimation`` substeps under fixed position targets
(the PD lives in the model's position actuators), so Python runs once per policy step, not per
substep. After it, one light pass per env (kinematics + COM velocities, ~6 µs) fills batched body
poses and velocities; contact sensors in the model report per-body contact forces.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from textop.control.sim_model import UNDESIRED_BODIES, SimConfig, build_model  # noqa: F401 (build_model: re-export)
from textop.robot import FEET_BODIES

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass
class SimState:
    """Batched robot state in world frame (N = number of envs). Angular velocities are world-frame."""

    root_pos: np.ndarray  # (N,3)
    root_quat: np.ndarray  # (N,4) wxyz
    root_lin_vel: np.ndarray  # (N,3) world
    root_ang_vel: np.ndarray  # (N,3) world
    dof_pos: np.ndarray  # (N,29)
    dof_vel: np.ndarray  # (N,29)
    body_pos: np.ndarray  # (N,30,3)
    body_quat: np.ndarray  # (N,30,4)
    body_lin_vel: np.ndarray  # (N,30,3) world, at the body frame origin
    body_ang_vel: np.ndarray  # (N,30,3) world
    foot_force: np.ndarray  # (N,2) N, net contact force magnitude per foot
    body_contact_force: np.ndarray  # (N, len(UNDESIRED_BODIES)) N


class BatchSim:
    """N independent G1 simulations (own MjModel each, for domain randomisation)."""

    def __init__(self, num_envs: int, cfg: SimConfig | None = None):
        self.cfg = cfg or SimConfig()
        self.num_envs = num_envs
        self.base_model = build_model(self.cfg)
        m = self.base_model
        self.models = [copy.copy(m) for _ in range(num_envs)]
        self.nthread = max(1, int(self.cfg.nthread))
        self._pool = rollout.Rollout(nthread=self.nthread if self.nthread > 1 else 0)
        self._datas = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._kin = mujoco.MjData(m)
        self.nstate = mujoco.mj_stateSize(m, STATE_SPEC)
        self.state = np.zeros((num_envs, self.nstate))
        self._qpos_adr = 1  # state = [time, qpos, qvel, act...]
        self._qvel_adr = 1 + m.nq
        self._ctrl = np.zeros((num_envs, self.cfg.decimation, m.nu))
        self._ctrl_xfrc = np.zeros((num_envs, self.cfg.decimation, m.nu + 6 * m.nbody))
        self._out_state = np.zeros((num_envs, self.cfg.decimation, self.nstate))
        self._out_sens = np.zeros((num_envs, self.cfg.decimation, m.nsensordata))
        self.sensordata = np.zeros((num_envs, m.nsensordata))

        def force_adr(body: str) -> int:  # force follows the "found" count in each contact sensor
            return int(m.sensor_adr[m.sensor(f"contact_{body}").id]) + 1

        self._foot_force_adr = np.array([force_adr(b) for b in FEET_BODIES])
        self._body_force_adr = np.array([force_adr(b) for b in UNDESIRED_BODIES])
        self.nbody = m.nbody - 1
        self._alloc_kinematics()
        d = self._kin
        mujoco.mj_resetData(m, d)
        d.qpos[2] = 0.8
        mujoco.mj_getState(m, d, self.state[0], STATE_SPEC)
        self.state[:] = self.state[0]
        self.update_kinematics()

    def _alloc_kinematics(self):
        n, b = self.num_envs, self.nbody
        self.xpos = np.zeros((n, b, 3))
        self.xquat = np.zeros((n, b, 4))
        self.cvel = np.zeros((n, b, 6))
        self.com = np.zeros((n, 3))

    # --- state access -------------------------------------------------------------------------------
    @property
    def qpos(self) -> np.ndarray:
        return self.state[:, self._qpos_adr : self._qpos_adr + self.base_model.nq]

    @property
    def qvel(self) -> np.ndarray:
        return self.state[:, self._qvel_adr : self._qvel_adr + self.base_model.nv]

    def set_qpos_qvel(self, ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Place envs ``ids`` at (qpos, qvel); free-joint angular velocity is in the body frame (MuJoCo)."""
        nq, nv = self.base_model.nq, self.base_model.nv
        self.state[ids, self._qpos_adr : self._qpos_adr + nq] = qpos
        self.state[ids, self._qvel_adr : self._qvel_adr + nv] = qvel
        self.state[ids, self._qvel_adr + nv :] = 0.0  # act, history, ...; time is left running
        self.sensordata[ids] = 0.0

    # --- stepping -----------------------------------------------------------------------------------
    def step(self, targets: np.ndarray, xfrc: np.ndarray | None = None) -> None:
        """Advance every env one policy step holding joint position targets (N,29) and, optionally,
        external world-frame wrenches at the bodies' COMs (N, nbody, 6: force, torque; the training assist)."""
        if xfrc is None:
            ctrl, spec = self._ctrl, mujoco.mjtState.mjSTATE_CTRL
            ctrl[:] = targets[:, None, :]
        else:
            ctrl, spec = self._ctrl_xfrc, mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
            nu = self.base_model.nu
            ctrl[:, :, :nu] = targets[:, None, :]
            ctrl[:, :, nu:] = xfrc.reshape(len(xfrc), 1, -1)
        self._pool.rollout(
            self.models, self._datas, self.state, ctrl, control_spec=spec, nstep=self.cfg.decimation,
            skip_checks=True, state=self._out_state, sensordata=self._out_sens,
        )  # fmt: skip
        self.state[:] = self._out_state[:, -1]
        self.sensordata[:] = self._out_sens[:, -1]
        self.update_kinematics()

    def update_kinematics(self, ids=None) -> None:
        """Body poses and COM-frame velocities of the current states (one small C pass per env)."""
        m, d = self.base_model, self._kin
        for i in range(self.num_envs) if ids is None else ids:
            mujoco.mj_setState(m, d, self.state[i], STATE_SPEC)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            self.xpos[i] = d.xpos[1:]
            self.xquat[i] = d.xquat[1:]
            self.cvel[i] = d.cvel[1:]
            self.com[i] = d.subtree_com[1]

    def read(self) -> SimState:
        qpos, qvel = self.qpos, self.qvel
        ang = self.cvel[:, :, :3]
        # cvel is the spatial velocity at the root's subtree COM; shift it to each body origin.
        lin = self.cvel[:, :, 3:] + np.cross(ang, self.xpos - self.com[:, None, :])
        return SimState(
            root_pos=qpos[:, :3].copy(), root_quat=qpos[:, 3:7].copy(),
            root_lin_vel=lin[:, 0].copy(), root_ang_vel=ang[:, 0].copy(),
            dof_pos=qpos[:, 7:].copy(), dof_vel=qvel[:, 6:].copy(),
            body_pos=self.xpos.copy(), body_quat=self.xquat.copy(), body_lin_vel=lin, body_ang_vel=ang.copy(),
            foot_force=np.linalg.norm(self.sensordata[:, self._foot_force_adr[:, None] + np.arange(3)], axis=-1),
            body_contact_force=np.linalg.norm(
                self.sensordata[:, self._body_force_adr[:, None] + np.arange(3)], axis=-1
            ),
        )  # fmt: skip

    def close(self) -> None:
        self._pool.close()

    def raw_step_rate(self, seconds: float = 1.0) -> float:
        """Policy steps/s of plain mj_step on one thread with this model (the single-core limit)."""
        import time

        m, d = self.base_model, mujoco.MjData(self.base_model)
        mujoco.mj_setState(m, d, self.state[0], STATE_SPEC)
        d.ctrl[:] = d.qpos[7:]
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            mujoco.mj_step(m, d, nstep=self.cfg.decimation)
            n += 1
        return n / (time.perf_counter() - t0)

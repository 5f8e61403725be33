"""In-process MuJoCo G1 as a RobotBackend: what ``textop run`` drives by default and what the sim
bridge serves over DDS.

Physics runs at 200 Hz with the last command held between sends, like the real robot's motor
drivers. The PD law of a JointCommand (kp, kd, dq target, feed-forward torque) is realised exactly
by the model's position actuators: their gain and affine bias are rewritten per command, so MuJoCo
integrates the damping implicitly (stable for any kd) and clamps the total torque at the effort
limit. Either a real-time thread steps it (``start()``), or the caller does (``step(n)``).
"""

from __future__ import annotations

import copy
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from textop.robot import DAMPING, DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES, NUM_DOF, STIFFNESS, load_model
from textop.robot.state import JointCommand, RobotState

log = logging.getLogger(__name__)

StepHook = Callable[[mujoco.MjModel, mujoco.MjData], None]


@dataclass
class MujocoConfig:
    timestep: float = 0.005  # s; 200 Hz physics
    realtime: bool = True  # start() launches a thread stepping on the wall clock; False: call step(n)
    integrator: str = "implicitfast"  # implicit actuator damping: stable with any kd in damping mode
    init_root_height: float = DEFAULT_ROOT_HEIGHT
    init_yaw: float = 0.0  # rad
    init_dof_pos: tuple[float, ...] | None = None  # default: textop.robot.DEFAULT_DOF_POS
    damp_kd: float = 8.0  # N m s/rad per joint in damping mode (Unitree's usual passive value)
    hold_initial_pose: bool = True  # before the first command: PD to the initial pose (else limp)
    max_lag_s: float = 0.1  # real-time thread: beyond this behind schedule, drop the backlog (log it)


class MujocoBackend:
    """The simulated G1 behind the RobotBackend protocol.

    ``model`` may be supplied (e.g. the tracker's training model) if it has 29 actuators on the
    JOINT_NAMES joints in that order; it is copied, never modified in place.
    """

    def __init__(self, config: MujocoConfig | None = None, model: mujoco.MjModel | None = None):
        self.config = cfg = config or MujocoConfig()
        src = model if model is not None else load_model(floor=True, actuators=True, timestep=cfg.timestep)
        self.model = copy.copy(src)
        self.model.opt.timestep = cfg.timestep
        it = mujoco.mjtIntegrator
        integrators = {"euler": it.mjINT_EULER, "implicitfast": it.mjINT_IMPLICITFAST, "implicit": it.mjINT_IMPLICIT,
                       "rk4": it.mjINT_RK4}  # fmt: skip
        if cfg.integrator not in integrators:
            raise ValueError(f"unknown integrator {cfg.integrator!r}; choose from {sorted(integrators)}")
        self.model.opt.integrator = integrators[cfg.integrator]
        self._check_model()
        self.data = mujoco.MjData(self.model)
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in JOINT_NAMES])
        self._vadr = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in JOINT_NAMES])
        self._imu = self._imu_sensors()
        self._lock = threading.RLock()
        self._pre_hooks: list[StepHook] = []
        self._post_hooks: list[StepHook] = []
        self._pushes: list[tuple[int, np.ndarray, float]] = []  # (body id, 6-d wrench, end time)
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._running = False
        self._paused = threading.Event()
        self.steps = 0
        self.lag_drops = 0
        self.reset()

    # --- setup -----------------------------------------------------------------------------
    def _check_model(self) -> None:
        m = self.model
        names = [m.joint(m.actuator_trnid[i, 0]).name for i in range(m.nu)]
        if m.nu != NUM_DOF or tuple(names) != JOINT_NAMES:
            raise ValueError(f"model needs 29 actuators on JOINT_NAMES in order, got {m.nu}: {names[:4]}...")
        if m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError("model's first joint must be the pelvis free joint")

    def _imu_sensors(self) -> dict[str, slice]:
        """Address of the pelvis IMU's gyro/accelerometer sensors if the model has them."""
        out = {}
        for i in range(self.model.nsensor):
            kind = self.model.sensor_type[i]
            adr, dim = self.model.sensor_adr[i], self.model.sensor_dim[i]
            name = self.model.sensor(i).name
            if "torso" in name:
                continue
            if kind == mujoco.mjtSensor.mjSENS_GYRO:
                out.setdefault("gyro", slice(adr, adr + dim))
            elif kind == mujoco.mjtSensor.mjSENS_ACCELEROMETER:
                out.setdefault("acc", slice(adr, adr + dim))
        return out

    def reset(self, dof_pos: np.ndarray | None = None, root_height: float | None = None, yaw: float | None = None):
        """Put the robot standing at the origin (initial pose) and zero the clock; keeps hooks."""
        cfg = self.config
        q0 = np.asarray(dof_pos if dof_pos is not None else (cfg.init_dof_pos or DEFAULT_DOF_POS), dtype=np.float64)
        yaw = cfg.init_yaw if yaw is None else yaw
        with self._lock:
            mujoco.mj_resetData(self.model, self.data)
            self.data.qpos[:3] = [0.0, 0.0, cfg.init_root_height if root_height is None else root_height]
            self.data.qpos[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
            self.data.qpos[self._qadr] = q0
            mujoco.mj_forward(self.model, self.data)
            self._pushes.clear()
            self.steps = 0
            if cfg.hold_initial_pose:
                self._apply(JointCommand(q=q0, kp=STIFFNESS.copy(), kd=DAMPING.copy()))
            else:
                self._apply_damping(0.0)

    # --- RobotBackend ----------------------------------------------------------------------
    def start(self) -> None:
        if self._running:
            return
        self._running = True
        if self.config.realtime:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="mujoco-200hz", daemon=True)
            self._thread.start()

    def read_state(self) -> RobotState | None:
        with self._lock:
            d = self.data
            quat = d.qpos[3:7].copy()
            ang_vel_body = d.qvel[3:6].copy()  # free joint: angular velocity in the body frame
            gyro = d.sensordata[self._imu["gyro"]].copy() if "gyro" in self._imu else ang_vel_body
            acc = d.sensordata[self._imu["acc"]].copy() if "acc" in self._imu else None
            return RobotState(
                time=float(d.time),
                dof_pos=d.qpos[self._qadr].copy(),
                dof_vel=d.qvel[self._vadr].copy(),
                base_quat=quat,
                base_ang_vel=gyro,
                dof_torque=d.actuator_force.copy(),
                base_acc=acc,
                root_pos=d.qpos[:3].copy(),
                root_lin_vel=d.qvel[:3].copy(),
                extra={"step": self.steps},
            )

    def send(self, command: JointCommand) -> None:
        with self._lock:
            self._apply(command)

    def damp(self) -> None:
        with self._lock:
            self._apply_damping(self.config.damp_kd)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        self._running = False

    # --- extras ----------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance n physics steps now (non-real-time use; also fine while the thread is off)."""
        for _ in range(n):
            with self._lock:
                self._step_locked()

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds of robot time pass: sleep in real-time mode, else step the physics."""
        if self.config.realtime and self._running:
            time.sleep(dt)
        else:
            self.step(max(1, round(dt / self.config.timestep)))

    def pause(self) -> None:
        """Freeze the real-time thread (state stops advancing, as when a robot's stream is lost)."""
        self._paused.set()

    def resume(self) -> None:
        self._paused.clear()

    @property
    def sim_time(self) -> float:
        return float(self.data.time)

    def qpos(self) -> np.ndarray:
        """Copy of the full MuJoCo qpos (root xyz, root quat wxyz, 29 joints): what a renderer needs."""
        with self._lock:
            return self.data.qpos.copy()

    def add_pre_step_hook(self, fn: StepHook) -> None:
        """Called under the lock before every physics step (perturbations, custom forces)."""
        self._pre_hooks.append(fn)

    def add_post_step_hook(self, fn: StepHook) -> None:
        """Called under the lock after every physics step (e.g. the sim bridge publishing state)."""
        self._post_hooks.append(fn)

    def remove_hook(self, fn: StepHook) -> None:
        for hooks in (self._pre_hooks, self._post_hooks):
            if fn in hooks:
                hooks.remove(fn)

    def push(self, force: np.ndarray, duration: float = 0.1, body: str = "pelvis", torque=(0.0, 0.0, 0.0)) -> None:
        """Apply a world-frame force (N) [+ torque] at a body's COM for ``duration`` s of sim time."""
        bid = self.model.body(body).id
        wrench = np.concatenate([np.asarray(force, float), np.asarray(torque, float)])
        with self._lock:
            self._pushes.append((bid, wrench, self.data.time + duration))
        log.info("push %s N on %s for %.2f s", np.round(wrench[:3], 1).tolist(), body, duration)

    # --- internals -------------------------------------------------------------------------
    def _apply(self, c: JointCommand) -> None:
        """Position actuator force = kp*ctrl + b0 - kp*q - kd*qdot; b0 = kd*dq* + tau_ff gives the full PD law."""
        kp = np.asarray(c.kp, dtype=np.float64)
        kd = np.asarray(c.kd, dtype=np.float64)
        m = self.model
        m.actuator_gainprm[:, 0] = kp
        m.actuator_biasprm[:, 0] = 0.0
        m.actuator_biasprm[:, 1] = -kp
        m.actuator_biasprm[:, 2] = -kd
        if c.dq is not None:
            m.actuator_biasprm[:, 0] += kd * np.asarray(c.dq, dtype=np.float64)
        if c.tau_ff is not None:
            m.actuator_biasprm[:, 0] += np.asarray(c.tau_ff, dtype=np.float64)
        self.data.ctrl[:] = c.q

    def _apply_damping(self, kd: float) -> None:
        self._apply(JointCommand(q=self.data.qpos[self._qadr].copy(), kp=np.zeros(NUM_DOF), kd=np.full(NUM_DOF, kd)))

    def _step_locked(self) -> None:
        d = self.data
        d.xfrc_applied[:] = 0.0
        if self._pushes:
            self._pushes = [p for p in self._pushes if p[2] > d.time]
            for bid, wrench, _ in self._pushes:
                d.xfrc_applied[bid] += wrench
        for fn in self._pre_hooks:
            fn(self.model, d)
        mujoco.mj_step(self.model, d)
        self.steps += 1
        for fn in self._post_hooks:
            fn(self.model, d)

    def _run(self) -> None:
        dt = self.config.timestep
        nxt = time.monotonic()
        while not self._stop.is_set():
            if self._paused.is_set():
                time.sleep(dt)
                nxt = time.monotonic()
                continue
            with self._lock:
                self._step_locked()
            nxt += dt
            delay = nxt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif -delay > self.config.max_lag_s:
                self.lag_drops += 1
                log.warning("sim %.0f ms behind real time; dropping the backlog", -delay * 1e3)
                nxt = time.monotonic()

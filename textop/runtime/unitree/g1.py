"""The real Unitree G1 (29 DoF) as a RobotBackend: low-level commands on rt/lowcmd, state from
rt/lowstate, over Cyclone DDS 0.10.

Nothing is published until ``start()`` has seen the robot's first LowState_ and the first
``send()``/``damp()`` arrives: the robot's ``mode_machine`` (its model/firmware mode) is read from
that state and echoed in every command, which the robot requires before it accepts commands; every
command carries the CRC-32 it checks. A keepalive thread republishes the latest command so the
motors are fed even between slow control ticks, and switches to damping by itself when the control
loop stops sending (``command_timeout_s``). Wrap it in ``textop.runtime.safety.SafetyLayer``.

The robot must be in low-level (debug) mode with its own locomotion controller released, e.g. via
the remote (L2+R2) or the vendor's motion-switcher service; this backend does not switch modes.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from textop.robot import NUM_DOF
from textop.robot.state import JointCommand, RobotState
from textop.runtime.unitree.messages import (
    MODE_PR,
    MOTOR_SLOT,
    TOPIC_LOWCMD,
    TOPIC_LOWSTATE,
    crc_ok,
    fill_lowcmd,
    new_lowcmd,
)  # fmt: skip

log = logging.getLogger(__name__)


@dataclass
class G1Config:
    net_iface: str  # interface facing the robot, e.g. "eth0" (robot at 192.168.123.161); "lo" for the sim bridge
    domain_id: int = 0
    publish_hz: float = 100.0  # keepalive: the latest command is (re)published at least this often
    command_timeout_s: float = 0.5  # no send() for this long -> the backend damps by itself
    first_state_timeout_s: float = 3.0  # start() fails if no LowState_ arrives within this
    damp_kd: float = 8.0  # N m s/rad in damping mode
    check_state_crc: bool = True  # drop LowState_ samples whose CRC is wrong
    dry_run: bool = False  # read state, never publish commands (latency checks with motors off)
    stamp_commands: bool = False  # sequence number in LowCmd_.reserve[0] (latency tests with the sim bridge)
    mode_pr: int = MODE_PR


class UnitreeG1Backend:
    """RobotBackend for the physical G1 (or the sim bridge on loopback)."""

    def __init__(self, net_iface: str | None = None, config: G1Config | None = None):
        if config is None:
            if not net_iface:
                raise ValueError("UnitreeG1Backend needs the network interface facing the robot (e.g. 'eth0')")
            config = G1Config(net_iface=net_iface)
        elif net_iface:
            config = dataclasses.replace(config, net_iface=net_iface)
        self.config = config
        from textop.runtime.unitree import idl  # noqa: F401 - clear error now if cyclonedds is missing

        self._lock = threading.Lock()
        self._state: RobotState | None = None
        self._state_arrived = threading.Event()
        self.mode_machine: int | None = None
        self._cmd = new_lowcmd()
        self._cmd_ready = False  # a command or damping has been requested
        self._damping = False
        self._last_send = 0.0
        self._last_pub = 0.0
        self._seq = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._participant = self._reader = self._writer = None
        # counters and recent timings (monotonic seconds) for diagnostics and benchmarks
        self.states_received = 0
        self.states_bad_crc = 0
        self.commands_published = 0
        self.sent_log: deque[tuple[int, float]] = deque(maxlen=20000)  # (seq, t_publish) if stamping
        self.state_log: deque[tuple[int, float]] = deque(maxlen=20000)  # (tick, t_receive)

    # --- RobotBackend ----------------------------------------------------------------------
    def start(self) -> None:
        if self._participant is not None:
            return
        from cyclonedds.core import Listener
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        from textop.runtime.unitree import dds
        from textop.runtime.unitree.idl import LowCmd_, LowState_

        cfg = self.config
        self._participant = dds.participant(cfg.domain_id, cfg.net_iface)
        self._reader = DataReader(
            self._participant, Topic(self._participant, TOPIC_LOWSTATE, LowState_), qos=dds.reader_qos(),
            listener=Listener(on_data_available=self._on_state),
        )  # fmt: skip
        if not cfg.dry_run:
            self._writer = DataWriter(self._participant, Topic(self._participant, TOPIC_LOWCMD, LowCmd_),
                                      qos=dds.writer_qos())  # fmt: skip
        if not self._state_arrived.wait(cfg.first_state_timeout_s):
            self.close()
            raise TimeoutError(
                f"no {TOPIC_LOWSTATE} from the G1 on {cfg.net_iface!r} (domain {cfg.domain_id}) within "
                f"{cfg.first_state_timeout_s:.1f} s: check the cable/interface, and that the robot is on"
            )
        log.info("G1 connected on %s: mode_machine=%s", cfg.net_iface, self.mode_machine)
        self._stop.clear()
        self._thread = threading.Thread(target=self._keepalive, name="g1-lowcmd", daemon=True)
        self._thread.start()

    def read_state(self) -> RobotState | None:
        return self._state

    def send(self, command: JointCommand) -> None:
        with self._lock:
            self._require_state()
            fill_lowcmd(self._cmd, command.q, command.kp, command.kd, command.dq, command.tau_ff,
                        mode_machine=self.mode_machine, mode_pr=self.config.mode_pr)  # fmt: skip
            self._cmd_ready, self._damping = True, False
            self._last_send = time.monotonic()
            self._publish_locked()

    def damp(self) -> None:
        with self._lock:
            if self.mode_machine is None:  # never connected: nothing to damp
                return
            self._set_damping_locked()
            self._publish_locked()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        with self._lock:
            if self._cmd_ready and self._writer is not None:
                self._set_damping_locked()
                for _ in range(3):  # leave the robot passive, not holding the last target
                    self._publish_locked()
        self._reader = self._writer = self._participant = None

    # --- internals -------------------------------------------------------------------------
    def _require_state(self) -> None:
        if self.mode_machine is None:
            raise RuntimeError("no LowState_ from the G1 yet: call start() first")

    def _set_damping_locked(self) -> None:
        s = self._state
        q = s.dof_pos if s is not None else np.zeros(NUM_DOF)
        fill_lowcmd(self._cmd, q, np.zeros(NUM_DOF), np.full(NUM_DOF, self.config.damp_kd),
                    mode_machine=self.mode_machine, mode_pr=self.config.mode_pr)  # fmt: skip
        self._cmd_ready, self._damping = True, True

    def _publish_locked(self) -> None:
        from textop.runtime.unitree.dds import write_cdr
        from textop.runtime.unitree.messages import lowcmd_to_cdr, seal

        if self._writer is None:
            return
        self._cmd["mode_machine"] = self.mode_machine  # follow the robot if it re-reports its mode
        if self.config.stamp_commands:
            self._seq += 1
            self._cmd["reserve"][0] = self._seq & 0xFFFFFFFF
        seal(self._cmd)
        write_cdr(self._writer, lowcmd_to_cdr(self._cmd))
        self._last_pub = now = time.monotonic()
        self.commands_published += 1
        if self.config.stamp_commands:
            self.sent_log.append((self._seq, now))

    def _keepalive(self) -> None:
        period = 1.0 / self.config.publish_hz
        while not self._stop.wait(period / 2):
            with self._lock:
                if not self._cmd_ready:
                    continue
                now = time.monotonic()
                if not self._damping and now - self._last_send > self.config.command_timeout_s:
                    log.error("no command from the control loop for %.2f s: G1 -> damping", now - self._last_send)
                    self._set_damping_locked()
                    self._publish_locked()
                elif now - self._last_pub >= period:
                    self._publish_locked()

    def _on_state(self, reader) -> None:
        from textop.runtime.unitree.dds import take_cdr
        from textop.runtime.unitree.messages import lowstate_from_cdr

        t = time.monotonic()
        try:  # a malformed sample must not kill the DDS listener thread
            samples = take_cdr(reader)
            a = lowstate_from_cdr(samples[-1]) if samples else None
        except Exception:
            log.exception("reading %s failed", TOPIC_LOWSTATE)
            return
        if a is not None:
            if self.config.check_state_crc and not crc_ok(a):
                self.states_bad_crc += 1
                if self.states_bad_crc in (1, 10, 100) or self.states_bad_crc % 1000 == 0:
                    log.warning("%d LowState_ samples with a bad CRC dropped", self.states_bad_crc)
                return
            self._state = lowstate_to_robot_state(a, t)
            self.mode_machine = int(a["mode_machine"])
            self.states_received += 1
            self.state_log.append((int(a["tick"]), t))
            self._state_arrived.set()


def lowstate_to_robot_state(a: np.ndarray, t: float) -> RobotState:
    """Packed LowState_ -> RobotState (JOINT_NAMES order; IMU quaternion is already wxyz)."""
    ms = a["motor_state"][MOTOR_SLOT]
    imu = a["imu_state"]
    return RobotState(
        time=t,
        dof_pos=ms["q"].astype(np.float64),
        dof_vel=ms["dq"].astype(np.float64),
        base_quat=imu["quaternion"].astype(np.float64),
        base_ang_vel=imu["gyroscope"].astype(np.float64),
        dof_torque=ms["tau_est"].astype(np.float64),
        base_acc=imu["accelerometer"].astype(np.float64),
        extra={
            "tick": int(a["tick"]),
            "mode_machine": int(a["mode_machine"]),
            "wireless_remote": a["wireless_remote"].tobytes(),
        },  # fmt: skip
    )

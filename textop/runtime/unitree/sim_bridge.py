"""MuJoCo G1 served over the robot's own DDS messages, so the real deploy path (UnitreeG1Backend +
SafetyLayer) can drive a simulated robot: sim2sim through the same bytes a G1 would see.

Like the robot, the bridge publishes LowState_ (with CRC and its ``mode_machine``) and accepts a
LowCmd_ only if its CRC is right and its ``mode_machine`` echoes the one it reports. By default the
physics stays frozen until the first valid command arrives (as if the robot hung on a gantry until
the controller took over), so a robot that waits for its controller does not fall meanwhile.

Run it in its own process so the traffic really crosses the network stack:
``python -m textop.runtime.unitree.sim_bridge --net lo``.
"""

from __future__ import annotations

import argparse
import json
import logging
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from textop.geometry import quat_to_euler
from textop.robot.state import JointCommand
from textop.runtime.sim import MujocoBackend, MujocoConfig
from textop.runtime.unitree.messages import (
    MODE_PR,
    MOTOR_SLOT,
    TOPIC_LOWCMD,
    TOPIC_LOWSTATE,
    crc_ok,
    lowcmd_joint_arrays,
    new_lowstate,
    seal,
)  # fmt: skip

log = logging.getLogger(__name__)


@dataclass
class BridgeConfig:
    net_iface: str = "lo"
    domain_id: int = 0
    state_hz: float = 200.0  # LowState_ rate (the physics rate; the robot itself sends 500 Hz)
    mode_machine: int = 5  # what the simulated robot reports and expects echoed back
    freeze_until_command: bool = True  # physics paused until the first valid LowCmd_


@dataclass
class BridgeStats:
    commands: int = 0
    bad_crc: int = 0
    bad_mode_machine: int = 0
    states_published: int = 0


class G1SimBridge:
    """Serves ``sim`` (a MujocoBackend, real-time) on rt/lowstate and rt/lowcmd."""

    def __init__(self, sim: MujocoBackend | None = None, config: BridgeConfig | None = None):
        self.config = config or BridgeConfig()
        self.sim = sim or MujocoBackend(MujocoConfig(realtime=True))
        from textop.runtime.unitree import idl  # noqa: F401 - clear error if cyclonedds is missing

        self.stats = BridgeStats()
        self.recv_log: deque[tuple[int, float]] = deque(maxlen=50000)  # (LowCmd_.reserve[0], t_receive)
        self.pub_log: deque[tuple[int, float]] = deque(maxlen=50000)  # (tick, t_publish)
        self._state = new_lowstate()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._participant = self._writer = self._reader = None
        self._started_physics = False

    def start(self) -> None:
        from cyclonedds.core import Listener
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        from textop.runtime.unitree import dds
        from textop.runtime.unitree.idl import LowCmd_, LowState_

        cfg = self.config
        p = self._participant = dds.participant(cfg.domain_id, cfg.net_iface)
        self._writer = DataWriter(p, Topic(p, TOPIC_LOWSTATE, LowState_), qos=dds.writer_qos())
        self._reader = DataReader(p, Topic(p, TOPIC_LOWCMD, LowCmd_), qos=dds.reader_qos(),
                                  listener=Listener(on_data_available=self._on_cmd))  # fmt: skip
        if cfg.freeze_until_command:
            self.sim.pause()
        else:
            self._started_physics = True
        self.sim.start()
        self._thread = threading.Thread(target=self._publish_loop, name="bridge-lowstate", daemon=True)
        self._thread.start()
        log.info("sim bridge serving %s/%s on %s (domain %d, mode_machine %d)", TOPIC_LOWSTATE, TOPIC_LOWCMD,
                 cfg.net_iface, cfg.domain_id, cfg.mode_machine)  # fmt: skip

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        self.sim.close()
        self._reader = self._writer = self._participant = None

    # --- internals -------------------------------------------------------------------------
    def _fill_state(self, tick: int) -> np.ndarray:
        s = self.sim.read_state()
        a = self._state
        a["mode_pr"], a["mode_machine"], a["tick"] = MODE_PR, self.config.mode_machine, tick & 0xFFFFFFFF
        ms = a["motor_state"]
        ms["mode"][MOTOR_SLOT] = 1
        ms["q"][MOTOR_SLOT] = s.dof_pos
        ms["dq"][MOTOR_SLOT] = s.dof_vel
        ms["tau_est"][MOTOR_SLOT] = s.dof_torque
        imu = a["imu_state"]
        imu["quaternion"] = s.base_quat
        imu["gyroscope"] = s.base_ang_vel
        if s.base_acc is not None:
            imu["accelerometer"] = s.base_acc
        imu["rpy"] = [float(v) for v in quat_to_euler(s.base_quat)]
        return seal(a)

    def _publish_loop(self) -> None:
        from textop.runtime.unitree.dds import write_cdr
        from textop.runtime.unitree.messages import lowstate_to_cdr

        period = 1.0 / self.config.state_hz
        nxt = time.monotonic()
        tick = 0
        while not self._stop.is_set():
            tick += 1
            try:
                write_cdr(self._writer, lowstate_to_cdr(self._fill_state(tick)))
            except Exception:  # keep serving; a robot does not stop publishing on one bad write
                log.exception("publishing %s failed", TOPIC_LOWSTATE)
            else:
                self.pub_log.append((tick, time.monotonic()))
                self.stats.states_published += 1
            nxt += period
            delay = nxt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                nxt = time.monotonic()

    def _on_cmd(self, reader) -> None:
        from textop.runtime.unitree.dds import take_cdr
        from textop.runtime.unitree.messages import lowcmd_from_cdr

        t = time.monotonic()
        try:
            samples = take_cdr(reader)
        except Exception:
            log.exception("reading %s failed", TOPIC_LOWCMD)
            return
        for raw in samples:
            try:
                a = lowcmd_from_cdr(raw)
            except ValueError as e:
                log.warning("malformed LowCmd_ dropped: %s", e)
                continue
            if not crc_ok(a):
                self.stats.bad_crc += 1
                if self.stats.bad_crc in (1, 10, 100):
                    log.warning("LowCmd_ with a bad CRC dropped (%d so far)", self.stats.bad_crc)
                continue
            if int(a["mode_machine"]) != self.config.mode_machine:
                self.stats.bad_mode_machine += 1
                if self.stats.bad_mode_machine in (1, 10, 100):
                    log.warning("LowCmd_ with mode_machine %d != %d ignored", int(a["mode_machine"]),
                                self.config.mode_machine)  # fmt: skip
                continue
            j = lowcmd_joint_arrays(a)
            self.sim.send(JointCommand(q=j["q"], kp=j["kp"], kd=j["kd"], dq=j["dq"], tau_ff=j["tau"]))
            self.stats.commands += 1
            self.recv_log.append((int(a["reserve"][0]), t))
            if not self._started_physics:
                self._started_physics = True
                self.sim.resume()
                log.info("first valid LowCmd_: physics running")


def main(argv: list[str] | None = None) -> None:
    """Serve the simulated G1 until Ctrl-C or ``--duration``; optionally dump timing logs as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--net", default="lo")
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--state-hz", type=float, default=200.0)
    ap.add_argument("--duration", type=float, default=0.0, help="seconds; 0 = until interrupted")
    ap.add_argument("--stats", default=None, help="write counters and timing logs to this JSON file at exit")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    bridge = G1SimBridge(config=BridgeConfig(net_iface=args.net, domain_id=args.domain, state_hz=args.state_hz))
    bridge.start()
    try:
        t_end = time.monotonic() + args.duration if args.duration > 0 else float("inf")
        while time.monotonic() < t_end:
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        final = bridge.sim.read_state()
        bridge.close()
        if args.stats:
            from pathlib import Path

            from textop.motion.motion import atomic_write

            out = {
                "stats": vars(bridge.stats), "recv_log": list(bridge.recv_log), "pub_log": list(bridge.pub_log),
                "final_root_pos": final.root_pos.tolist(), "final_dof_pos": final.dof_pos.tolist(),
                "sim_time": final.time, "lag_drops": bridge.sim.lag_drops,
            }  # fmt: skip
            atomic_write(Path(args.stats), lambda p: Path(p).write_text(json.dumps(out)))
        log.info("sim bridge stopped: %s", vars(bridge.stats))


if __name__ == "__main__":
    main()

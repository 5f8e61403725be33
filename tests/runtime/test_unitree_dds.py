"""The real deploy path over DDS: IDL round trips, and UnitreeG1Backend + SafetyLayer holding the
simulated G1 served by the sim bridge in another process over loopback."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

cyclonedds = pytest.importorskip(
    "cyclonedds.idl", reason="cyclonedds 0.10.2 binding not installed (run scripts/setup-robot)"
)

from textop.robot import DAMPING, DEFAULT_DOF_POS, NUM_DOF, STIFFNESS  # noqa: E402
from textop.runtime.backend import JointCommand  # noqa: E402
from textop.runtime.safety import SafetyConfig, SafetyLayer, pelvis_tilt  # noqa: E402
from textop.runtime.unitree import idl  # noqa: E402
from textop.runtime.unitree.g1 import G1Config, UnitreeG1Backend, lowstate_to_robot_state  # noqa: E402
from textop.runtime.unitree.messages import (  # noqa: E402
    MOTOR_SLOT,
    crc_ok,
    fill_lowcmd,
    new_lowcmd,
    new_lowstate,
    seal,
)  # fmt: skip


def test_idl_type_names_match_the_robot():
    assert idl.LowCmd_.__idl_typename__ == "unitree_hg.msg.dds_.LowCmd_"
    assert idl.LowState_.__idl_typename__ == "unitree_hg.msg.dds_.LowState_"
    assert idl.MotorCmd_.__idl_typename__ == "unitree_hg.msg.dds_.MotorCmd_"


def test_lowcmd_roundtrip_through_cdr():
    rng = np.random.default_rng(0)
    a = fill_lowcmd(new_lowcmd(), rng.standard_normal(NUM_DOF), np.full(NUM_DOF, 40.0), np.ones(NUM_DOF),
                    rng.standard_normal(NUM_DOF), rng.standard_normal(NUM_DOF), mode_machine=5)  # fmt: skip
    a["reserve"][0] = 1234
    seal(a)
    wire = idl.lowcmd_to_idl(a).serialize()
    b = idl.lowcmd_from_idl(idl.LowCmd_.deserialize(wire))
    assert b.tobytes() == a.tobytes() and crc_ok(b)


def test_lowstate_roundtrip_and_robot_state():
    a = new_lowstate()
    a["mode_machine"], a["tick"] = 5, 77
    a["motor_state"]["q"][MOTOR_SLOT] = np.linspace(-1, 1, NUM_DOF)
    a["imu_state"]["quaternion"] = [0.9, 0.1, 0.0, np.sqrt(1 - 0.82)]
    a["imu_state"]["gyroscope"] = [0.1, 0.2, 0.3]
    a["wireless_remote"][5] = 200
    seal(a)
    b = idl.lowstate_from_idl(idl.LowState_.deserialize(idl.lowstate_to_idl(a).serialize()))
    assert b.tobytes() == a.tobytes() and crc_ok(b)
    s = lowstate_to_robot_state(b, 1.5)
    np.testing.assert_allclose(s.dof_pos, np.linspace(-1, 1, NUM_DOF), atol=1e-6)
    np.testing.assert_allclose(s.base_quat, [0.9, 0.1, 0.0, np.sqrt(1 - 0.82)], atol=1e-6)
    assert s.extra["tick"] == 77 and s.extra["mode_machine"] == 5 and s.time == 1.5


def test_fast_cdr_codec_equals_idl_serialisation():
    from textop.runtime.unitree.messages import lowcmd_from_cdr, lowcmd_to_cdr, lowstate_from_cdr, lowstate_to_cdr

    rng = np.random.default_rng(4)
    a = fill_lowcmd(new_lowcmd(), rng.standard_normal(NUM_DOF), np.full(NUM_DOF, 40.0), np.ones(NUM_DOF),
                    mode_machine=5)  # fmt: skip
    assert lowcmd_to_cdr(a) == idl.lowcmd_to_idl(a).serialize()
    assert lowcmd_from_cdr(idl.lowcmd_to_idl(a).serialize()).tobytes() == a.tobytes()
    s = new_lowstate()
    ms = s["motor_state"]
    for k in ("q", "dq", "ddq", "tau_est", "vol"):
        ms[k] = rng.standard_normal(35)
    ms["mode"], ms["temperature"] = rng.integers(0, 255, 35), rng.integers(-99, 99, (35, 2))
    ms["sensor"], ms["reserve"] = rng.integers(0, 999, (35, 2)), rng.integers(0, 9, (35, 4))
    s["imu_state"]["quaternion"], s["imu_state"]["temperature"] = rng.standard_normal(4), -7
    s["wireless_remote"], s["version"], s["tick"] = rng.integers(0, 255, 40), [1, 2], 3
    seal(s)
    assert lowstate_to_cdr(s) == idl.lowstate_to_idl(s).serialize()
    assert lowstate_from_cdr(idl.lowstate_to_idl(s).serialize()).tobytes() == s.tobytes()


def test_keepalive_damps_when_control_loop_stops_and_dry_run_is_silent():
    """In-process bridge (same code, no second process): logic of the backend's own fallbacks."""
    from textop.runtime.unitree.sim_bridge import BridgeConfig, G1SimBridge

    bridge = G1SimBridge(config=BridgeConfig(net_iface="lo", freeze_until_command=False))
    bridge.start()
    dry = UnitreeG1Backend(config=G1Config(net_iface="lo", dry_run=True, first_state_timeout_s=10))
    g1 = UnitreeG1Backend(config=G1Config(net_iface="lo", command_timeout_s=0.3, first_state_timeout_s=10))
    try:
        dry.start()
        dry.send(JointCommand(q=DEFAULT_DOF_POS, kp=STIFFNESS, kd=DAMPING))
        assert dry.read_state() is not None and dry.commands_published == 0 and dry.mode_machine == 5
        g1.start()
        g1.send(JointCommand(q=DEFAULT_DOF_POS, kp=STIFFNESS * 10, kd=DAMPING * 3))
        time.sleep(0.15)
        assert bridge.stats.commands >= 2  # keepalive republishes between sends
        assert bridge.sim.model.actuator_gainprm[0, 0] == pytest.approx(STIFFNESS[0] * 10, rel=1e-5)
        time.sleep(0.5)  # > command_timeout_s without send(): the backend damps by itself
        assert g1._damping
        assert np.all(bridge.sim.model.actuator_gainprm[:, 0] == 0)
        assert np.allclose(-bridge.sim.model.actuator_biasprm[:, 2], 8.0)
    finally:
        g1.close()
        dry.close()
        bridge.close()


def test_backend_requires_interface():
    with pytest.raises(ValueError, match="network interface"):
        UnitreeG1Backend()


@pytest.mark.slow
def test_sim_bridge_holds_default_pose_through_deploy_path(tmp_path):
    stats_path = tmp_path / "bridge.json"
    bridge = subprocess.Popen(
        [sys.executable, "-m", "textop.runtime.unitree.sim_bridge", "--net", "lo", "--stats", str(stats_path)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    k = 10.0  # open-loop stand gains (no policy here)
    kp, kd = STIFFNESS * k, DAMPING * np.sqrt(k)
    g1 = UnitreeG1Backend(config=G1Config(net_iface="lo", stamp_commands=True, first_state_timeout_s=30.0))
    safe = SafetyLayer(g1, SafetyConfig(ramp_s=0.5, ramp_kp=tuple(kp), ramp_kd=tuple(kd), first_state_timeout_s=30))
    try:
        safe.start()
        assert safe.tripped is None, safe.tripped
        states0, t0 = g1.states_received, time.monotonic()
        nxt, ticks, worst_err, worst_tilt = t0, 0, 0.0, 0.0
        while time.monotonic() - t0 < 3.0:
            s = safe.read_state()
            worst_err = max(worst_err, float(np.abs(s.dof_pos - DEFAULT_DOF_POS).max()))
            worst_tilt = max(worst_tilt, pelvis_tilt(s.base_quat))
            safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=kp, kd=kd))
            ticks += 1
            nxt += 0.02
            time.sleep(max(0.0, nxt - time.monotonic()))
        elapsed = time.monotonic() - t0
        state_hz = (g1.states_received - states0) / elapsed
        assert safe.tripped is None, safe.tripped
        assert ticks / elapsed > 45, f"control loop {ticks / elapsed:.1f} Hz"
        assert state_hz > 120, f"state stream {state_hz:.0f} Hz over DDS"
        assert worst_err < 0.08 and worst_tilt < 0.15, (worst_err, worst_tilt)

        # Corrupt commands (bad CRC, wrong mode_machine) must be rejected by the bridge like the robot.
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        from textop.runtime.unitree import dds

        p = g1._participant
        w = DataWriter(p, Topic(p, "rt/lowcmd", idl.LowCmd_), qos=dds.writer_qos())
        limp = fill_lowcmd(new_lowcmd(), DEFAULT_DOF_POS, np.zeros(NUM_DOF), np.zeros(NUM_DOF), mode_machine=5)
        limp["crc"] ^= 1
        wrong_mode = fill_lowcmd(new_lowcmd(), DEFAULT_DOF_POS, np.zeros(NUM_DOF), np.zeros(NUM_DOF), mode_machine=3)
        time.sleep(0.3)  # discovery of the new writer
        for _ in range(3):
            w.write(idl.lowcmd_to_idl(limp))
            w.write(idl.lowcmd_to_idl(wrong_mode))
            time.sleep(0.01)
        t1 = time.monotonic()
        while time.monotonic() - t1 < 0.5:  # keep holding while the bridge handles them
            safe.read_state()
            safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=kp, kd=kd))
            time.sleep(0.02)

        # Stop the bridge while still holding: its final state is the held pose; then the stream is gone.
        bridge.send_signal(signal.SIGINT)
        t_stop = time.monotonic()
        while bridge.poll() is None and time.monotonic() - t_stop < 20:  # keep holding until it is gone
            safe.read_state()
            safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=kp, kd=kd))
            time.sleep(0.02)
        if bridge.poll() is None:  # seen on a loaded machine: a slow shutdown; the lost stream is the point
            bridge.kill()
            bridge.wait(timeout=10)
        t_gone = time.monotonic()
        while safe.tripped is None and time.monotonic() - t_gone < 3.0:
            safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=kp, kd=kd))
            time.sleep(0.01)
        assert safe.tripped is not None and safe.tripped.reason == "state_timeout", safe.tripped
    finally:
        safe.close()
        if bridge.poll() is None:
            bridge.kill()
    out = json.loads(stats_path.read_text())
    st = out["stats"]
    assert st["bad_crc"] == 3 and st["bad_mode_machine"] == 3, st
    assert st["commands"] >= 150, st
    assert out["final_root_pos"][2] > 0.7, out["final_root_pos"]
    sent = dict(g1.sent_log)
    lat = np.array([t - sent[q] for q, t in out["recv_log"] if q in sent])
    pub = dict((int(k), t) for k, t in out["pub_log"])
    slat = np.array([t - pub[k] for k, t in g1.state_log if k in pub])
    assert len(lat) > 100 and len(slat) > 300
    print(f"\nDDS loopback: control {ticks / elapsed:.1f} Hz, state {state_hz:.0f} Hz; "
          f"cmd latency p50 {1e3 * np.median(lat):.2f} ms p99 {1e3 * np.percentile(lat, 99):.2f} ms; "
          f"state latency p50 {1e3 * np.median(slat):.2f} ms p99 {1e3 * np.percentile(slat, 99):.2f} ms")  # fmt: skip
    assert np.median(lat) < 0.005 and np.median(slat) < 0.005

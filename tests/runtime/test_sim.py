"""MujocoBackend: PD via actuators, held commands, IMU-like state, perturbations, real-time stepping."""

import time

import numpy as np
import pytest

from textop.robot import DAMPING, DEFAULT_DOF_POS, EFFORT_LIMIT, NUM_DOF, STIFFNESS
from textop.runtime.backend import JointCommand
from textop.runtime.sim import MujocoBackend, MujocoConfig

STAND_GAIN = 10.0  # open-loop PD needs ~8x the tracking gains to stand without a policy


def stand_cmd(k: float = STAND_GAIN) -> JointCommand:
    return JointCommand(q=DEFAULT_DOF_POS.copy(), kp=STIFFNESS * k, kd=DAMPING * np.sqrt(k))


def test_state_shape_and_initial_pose():
    b = MujocoBackend(MujocoConfig(realtime=False))
    s = b.read_state()
    assert s.dof_pos.shape == (NUM_DOF,) and s.dof_vel.shape == (NUM_DOF,)
    np.testing.assert_allclose(s.dof_pos, DEFAULT_DOF_POS)
    np.testing.assert_allclose(s.base_quat, [1, 0, 0, 0])
    assert s.time == 0.0 and b.qpos().shape == (36,)


def test_stands_with_held_command_and_imu_reads_upright():
    b = MujocoBackend(MujocoConfig(realtime=False))
    b.send(stand_cmd())
    b.step(600)  # 3 s at 200 Hz
    s = b.read_state()
    assert s.time == pytest.approx(3.0)
    assert s.root_pos[2] > 0.7
    assert np.abs(s.dof_pos - DEFAULT_DOF_POS).max() < 0.05
    assert abs(s.base_quat[0]) > 0.99  # upright
    assert np.linalg.norm(s.base_ang_vel) < 0.2
    assert s.base_acc[2] == pytest.approx(9.81, abs=0.5)  # accelerometer feels gravity up
    assert np.all(np.abs(s.dof_torque) <= EFFORT_LIMIT + 1e-6)


def test_damping_falls_and_push_moves():
    b = MujocoBackend(MujocoConfig(realtime=False))
    b.send(stand_cmd())
    b.step(100)
    x0 = b.read_state().root_pos[1]
    b.push([0.0, 300.0, 0.0], duration=0.1)
    b.step(20)
    assert b.read_state().root_lin_vel[1] > 0.3 and b.read_state().root_pos[1] > x0
    b.damp()
    b.step(800)
    assert b.read_state().root_pos[2] < 0.5  # limp robot does not stand


def test_pd_law_matches_command_terms():
    """Actuator force equals kp(q*-q) + kd(dq*-dq) + tau_ff within the effort limit."""
    b = MujocoBackend(MujocoConfig(realtime=False))
    rng = np.random.default_rng(0)
    c = JointCommand(q=DEFAULT_DOF_POS + 0.05 * rng.standard_normal(NUM_DOF), kp=STIFFNESS, kd=DAMPING,
                     dq=0.1 * rng.standard_normal(NUM_DOF), tau_ff=0.5 * rng.standard_normal(NUM_DOF))  # fmt: skip
    b.send(c)
    b.step(1)
    import mujoco

    mujoco.mj_forward(b.model, b.data)
    s = b.read_state()
    want = c.kp * (c.q - s.dof_pos) + c.kd * (c.dq - s.dof_vel) + c.tau_ff
    np.testing.assert_allclose(s.dof_torque, np.clip(want, -EFFORT_LIMIT, EFFORT_LIMIT), atol=1e-6)


def test_realtime_thread_steps_at_200hz_and_pause_freezes():
    b = MujocoBackend(MujocoConfig(realtime=True))
    b.send(stand_cmd())
    b.start()
    try:
        time.sleep(0.5)
        t0, w0 = b.read_state().time, time.monotonic()
        time.sleep(1.0)
        t1, w1 = b.read_state().time, time.monotonic()
        rate = (t1 - t0) / (w1 - w0)
        assert 0.6 < rate < 1.1, f"sim ran at {rate:.2f}x real time"
        b.pause()
        time.sleep(0.05)
        ta = b.read_state().time
        time.sleep(0.2)
        assert b.read_state().time == ta
        b.resume()
        time.sleep(0.1)
        assert b.read_state().time > ta
    finally:
        b.close()


def test_hooks_and_bad_model():
    b = MujocoBackend(MujocoConfig(realtime=False))
    seen = []
    b.add_post_step_hook(lambda m, d: seen.append(d.time))
    b.step(3)
    assert seen == pytest.approx([0.005, 0.01, 0.015])
    with pytest.raises(ValueError, match="integrator"):
        MujocoBackend(MujocoConfig(integrator="bogus"))
    from textop.robot import load_model

    with pytest.raises(ValueError, match="29 actuators"):
        MujocoBackend(model=load_model(floor=True, actuators=False))

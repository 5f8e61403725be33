"""Safety layer on the MuJoCo backend: NaN -> damping, stale state -> damping, clamps, fall -> damping."""

import threading
import time

import numpy as np
import pytest

from textop.robot import DAMPING, DEFAULT_DOF_POS, EFFORT_LIMIT, NUM_DOF, STIFFNESS, joint_limits
from textop.runtime.backend import JointCommand
from textop.runtime.safety import SafetyConfig, SafetyLayer, SafetyTripped, pelvis_tilt
from textop.runtime.sim import MujocoBackend, MujocoConfig

K = 10.0  # stand gains (see test_sim)
KP, KD = STIFFNESS * K, DAMPING * np.sqrt(K)


class Recorder:
    """Passes through to a backend and keeps what reached it."""

    def __init__(self, inner):
        self.inner, self.sent, self.damped = inner, [], 0

    def start(self):
        self.inner.start()

    def read_state(self):
        return self.inner.read_state()

    def send(self, c):
        self.sent.append(c)
        self.inner.send(c)

    def damp(self):
        self.damped += 1
        self.inner.damp()

    def close(self):
        self.inner.close()

    def advance(self, dt):
        self.inner.advance(dt)


def offline(ramp_s=0.0, **kw):
    """Non-real-time sim + safety on the sim clock (no watchdog thread: deterministic)."""
    sim = MujocoBackend(MujocoConfig(realtime=False))
    rec = Recorder(sim)
    cfg = SafetyConfig(ramp_s=ramp_s, ramp_kp=tuple(KP), ramp_kd=tuple(KD), watchdog_hz=0, **kw)
    safe = SafetyLayer(rec, cfg, clock=lambda: sim.sim_time)
    return sim, rec, safe


def is_damping(sim):
    return np.all(sim.model.actuator_gainprm[:, 0] == 0) and np.all(sim.model.actuator_biasprm[:, 2] < 0)


def test_nan_command_latches_damping():
    sim, rec, safe = offline()
    safe.start()
    safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=KP, kd=KD))
    sim.step(4)
    bad = DEFAULT_DOF_POS.copy()
    bad[7] = np.nan
    safe.send(JointCommand(q=bad, kp=KP, kd=KD))
    assert safe.tripped.reason == "nan_command" and is_damping(sim)
    n = len(rec.sent)
    safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=KP, kd=KD))  # ignored while latched
    assert len(rec.sent) == n and safe.stats.dropped_while_tripped == 1 and is_damping(sim)
    safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=KP, kd=KD, tau_ff=np.full(NUM_DOF, np.inf)))
    assert len(safe.stats.trips) == 1  # one trip, logged once
    safe.rearm()
    safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=KP, kd=KD))
    assert len(rec.sent) == n + 1 and not is_damping(sim)


def test_inf_gain_trips():
    sim, rec, safe = offline()
    safe.start()
    kd = KD.copy()
    kd[0] = np.inf
    safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=KP, kd=kd))
    assert safe.tripped.reason == "nan_command" and "kd" in safe.tripped.detail


def test_stale_state_trips_within_watchdog_timeout():
    sim = MujocoBackend(MujocoConfig(realtime=True))
    sim.send(JointCommand(q=DEFAULT_DOF_POS, kp=KP, kd=KD))
    safe = SafetyLayer(sim, SafetyConfig(ramp_s=0.2, ramp_kp=tuple(KP), ramp_kd=tuple(KD)))
    trips = []
    safe.on_trip(trips.append)
    safe.start()
    try:
        time.sleep(0.3)
        assert safe.tripped is None, safe.tripped
        t0 = time.monotonic()
        sim.pause()  # the stream stops; nobody calls read_state: the watchdog must notice
        while safe.tripped is None and time.monotonic() - t0 < 2.0:
            time.sleep(0.005)
        dt = time.monotonic() - t0
        assert trips and trips[0].reason == "state_timeout", trips
        assert 0.09 < dt < 0.5, f"detected after {dt:.3f} s"
        assert is_damping(sim)
    finally:
        safe.close()


def test_no_state_at_start_raises():
    class Silent:
        def start(self): ...
        def read_state(self):
            return None

        def send(self, c):
            raise AssertionError("must not send")

        def damp(self):
            self.damped = True

        def close(self): ...

    b = Silent()
    safe = SafetyLayer(b, SafetyConfig(first_state_timeout_s=0.2, watchdog_hz=0))
    with pytest.raises(SafetyTripped):
        safe.start()
    assert safe.tripped.reason == "no_state" and b.damped


def test_position_and_torque_clamps():
    sim, rec, safe = offline()
    safe.start()
    lo, hi = joint_limits(soft=True).T
    cur = sim.read_state().dof_pos
    wild = DEFAULT_DOF_POS + 10.0 * np.sign(np.arange(NUM_DOF) % 2 - 0.5)  # far outside every limit
    safe.send(JointCommand(q=wild, kp=np.full(NUM_DOF, 1e4), kd=np.full(NUM_DOF, -3.0),
                           tau_ff=np.full(NUM_DOF, 1e3)))  # fmt: skip
    c = rec.sent[-1]
    assert np.all(c.q >= lo - 1e-12) and np.all(c.q <= hi + 1e-12)
    assert np.all(c.kp <= 500.0) and np.all(c.kd >= 0.0)
    assert np.all(np.abs(c.tau_ff) <= EFFORT_LIMIT + 1e-9)
    tau = c.kp * (c.q - cur) + c.tau_ff
    assert np.all(np.abs(tau) <= EFFORT_LIMIT + 1e-6), np.abs(tau) - EFFORT_LIMIT
    assert safe.stats.clamped_position == 1 and safe.stats.clamped_torque == 1
    # A modest in-range command passes unchanged.
    ok = DEFAULT_DOF_POS + 0.01
    safe.send(JointCommand(q=ok, kp=STIFFNESS, kd=DAMPING))
    np.testing.assert_allclose(rec.sent[-1].q, ok)
    assert safe.tripped is None


def test_fall_trips_damping():
    sim, rec, safe = offline()
    safe.start()
    safe.send(JointCommand(q=DEFAULT_DOF_POS, kp=KP, kd=KD))
    sim.push([400.0, 0.0, 0.0], duration=0.3)  # shove it over
    for _ in range(600):
        sim.step(4)
        safe.read_state()
        if safe.tripped:
            break
    assert safe.tripped is not None and safe.tripped.reason == "fall", safe.tripped
    assert is_damping(sim) and rec.damped >= 1
    assert sim.read_state().root_pos[2] > 0.3 or "tilt" in safe.tripped.detail


def test_start_ramps_smoothly_to_default():
    sim, rec, safe = offline(ramp_s=1.0)
    start = DEFAULT_DOF_POS.copy()
    start[[15, 22]] += 0.6  # arms raised
    start[[18, 25]] -= 0.4
    sim.reset(dof_pos=start)
    safe.start()
    qs = np.array([c.q for c in rec.sent])
    assert len(qs) == 50
    np.testing.assert_allclose(qs[-1], DEFAULT_DOF_POS, atol=1e-9)
    assert np.abs(np.diff(qs, axis=0)).max() < 0.03  # no target jump (0.6 rad over 50 ticks, cosine)
    assert np.abs(sim.read_state().dof_pos - DEFAULT_DOF_POS).max() < 0.1
    assert safe.tripped is None


def test_estop_from_another_thread():
    sim, rec, safe = offline()
    safe.start()
    t = threading.Thread(target=safe.estop, args=("web button",))
    t.start()
    t.join()
    assert safe.tripped.reason == "estop" and safe.tripped.detail == "web button" and is_damping(sim)


def test_pelvis_tilt():
    assert pelvis_tilt(np.array([1.0, 0, 0, 0])) == pytest.approx(0.0)
    a = 0.7
    assert pelvis_tilt(np.array([np.cos(a / 2), np.sin(a / 2), 0, 0])) == pytest.approx(a)
    assert pelvis_tilt(np.array([np.cos(a / 2), 0, 0, np.sin(a / 2)])) == pytest.approx(0.0, abs=1e-7)  # yaw

"""Safety layer around any RobotBackend: the only path from the control loop to a real motor.

It moves the robot slowly to the default pose before control starts, clamps every target to the
soft joint limits and to what the motor can push (|kp (q* - q) + tau_ff| <= effort limit, so a
jump in the reference cannot command a torque step beyond saturation), and latches damping mode on
an e-stop call, a fall (pelvis tilt, or height where the backend knows it), a non-finite command,
or a state stream silent for 0.1 s. A background watchdog checks state freshness and falls even
when the control loop itself hangs. Once tripped, commands are ignored until ``rearm()``.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from textop.geometry import pelvis_tilt
from textop.robot import DAMPING, DEFAULT_DOF_POS, EFFORT_LIMIT, NUM_DOF, STIFFNESS, joint_limits
from textop.robot.state import JointCommand, RobotState
from textop.runtime.backend import RobotBackend

log = logging.getLogger(__name__)


@dataclass
class SafetyConfig:
    rate_hz: float = 50.0  # pace of the start ramp's commands
    ramp_s: float = 3.0  # slow move to the default pose in start(); 0 = none
    ramp_kp: tuple[float, ...] | None = None  # gains during the ramp (default: the model's STIFFNESS)
    ramp_kd: tuple[float, ...] | None = None  # (default: DAMPING)
    default_pose: tuple[float, ...] | None = None  # default: textop.robot.DEFAULT_DOF_POS
    soft_limits: bool = True  # clamp targets to the soft (90 %) joint range, else the hard range
    torque_margin: float = 1.0  # spring + feed-forward torque capped at this fraction of the effort limit
    kp_max: float = 500.0  # N m/rad, any joint
    kd_max: float = 50.0  # N m s/rad
    max_tilt: float = 1.0  # rad between pelvis z and world up beyond which the robot has fallen
    min_height: float = 0.3  # m pelvis height (only where the backend reports root_pos)
    state_timeout_s: float = 0.1  # no new state sample for this long -> damping
    first_state_timeout_s: float = 3.0  # start(): wait this long for the first state
    watchdog_hz: float = 200.0  # background checks; 0 = check only inside read_state()/send()


@dataclass
class Trip:
    time: float  # safety clock
    reason: str  # "estop" | "fall" | "nan_command" | "state_timeout" | "no_state" | ...
    detail: str


@dataclass
class SafetyStats:
    commands: int = 0
    dropped_while_tripped: int = 0
    clamped_position: int = 0  # commands with >= 1 target moved by the joint-limit clamp
    clamped_torque: int = 0  # ... by the torque clamp
    trips: list[Trip] = field(default_factory=list)


class SafetyTripped(RuntimeError):
    pass


class SafetyLayer:
    """RobotBackend wrapper enforcing the limits above; thread-safe.

    ``clock`` is the watchdog's time base: the wall clock for real-time runs; pass a sim clock for
    non-real-time stepping (then a stalled stream is not detectable, by design).
    """

    def __init__(
        self, backend: RobotBackend, config: SafetyConfig | None = None, clock: Callable[[], float] = time.monotonic
    ):
        self.backend = backend
        self.config = cfg = config or SafetyConfig()
        self.clock = clock
        lim = joint_limits(soft=cfg.soft_limits)
        self.q_lo, self.q_hi = lim[:, 0].copy(), lim[:, 1].copy()
        self.effort = EFFORT_LIMIT * cfg.torque_margin
        self.default_pose = np.asarray(cfg.default_pose if cfg.default_pose is not None else DEFAULT_DOF_POS, float)
        self.stats = SafetyStats()
        self._lock = threading.RLock()
        self._trip: Trip | None = None
        self._callbacks: list[Callable[[Trip], None]] = []
        self._state: RobotState | None = None
        self._state_time: float | None = None  # backend time of the newest sample
        self._fresh_at: float | None = None  # safety clock when it arrived
        self._armed_at: float | None = None
        self._watchdog: threading.Thread | None = None
        self._stop = threading.Event()

    # --- status --------------------------------------------------------------------------
    @property
    def tripped(self) -> Trip | None:
        return self._trip

    def on_trip(self, fn: Callable[[Trip], None]) -> None:
        """Register a callback (UI, recorder) called once per trip, from whichever thread tripped."""
        self._callbacks.append(fn)

    # --- RobotBackend ----------------------------------------------------------------------
    def start(self) -> None:
        """Start the backend, wait for its first state, arm the watchdog, then ramp to the default pose."""
        cfg = self.config
        self.backend.start()
        self._armed_at = self.clock()
        deadline = time.monotonic() + cfg.first_state_timeout_s
        while self.read_state() is None:
            if time.monotonic() > deadline:
                self.trip("no_state", f"no robot state within {cfg.first_state_timeout_s:.1f} s of start")
                raise SafetyTripped("no robot state arrived; is the robot (or sim bridge) publishing?")
            self._wait(0.01)
        if cfg.watchdog_hz > 0 and self._watchdog is None:
            self._stop.clear()
            self._watchdog = threading.Thread(target=self._watch, name="safety-watchdog", daemon=True)
            self._watchdog.start()
        if cfg.ramp_s > 0:
            self.move_to_default(cfg.ramp_s)

    def read_state(self) -> RobotState | None:
        s = self.backend.read_state()
        self._observe(s)
        return s

    def send(self, command: JointCommand) -> None:
        with self._lock:
            if self._trip is not None:
                self.stats.dropped_while_tripped += 1
                return
            self.stats.commands += 1
            bad = [k for k in ("q", "kp", "kd", "dq", "tau_ff") if not _finite(getattr(command, k))]
            if bad:
                self.trip("nan_command", f"non-finite values in command field(s) {', '.join(bad)}")
                return
            self._check_fresh()
            if self._trip is not None:
                return
            if self._state is None:
                self.trip("no_state", "command before any robot state")
                return
            safe = self.clamp(command, self._state)
        self.backend.send(safe)

    def damp(self) -> None:
        self.estop("damp() requested")

    def close(self) -> None:
        self._stop.set()
        if self._watchdog is not None:
            self._watchdog.join(timeout=1.0)
            self._watchdog = None
        try:
            self.backend.damp()
        finally:
            self.backend.close()

    # --- safety actions --------------------------------------------------------------------
    def estop(self, reason: str = "e-stop") -> None:
        """E-stop from a key, web button or API: damping, latched."""
        self.trip("estop", reason)

    def trip(self, reason: str, detail: str) -> None:
        with self._lock:
            if self._trip is not None:
                return
            self._trip = trip = Trip(self.clock(), reason, detail)
            self.stats.trips.append(trip)
            log.error("SAFETY TRIP [%s] %s -> damping mode latched", reason, detail)
            try:
                self.backend.damp()
            except Exception:  # damping must be attempted even if logging/callbacks fail later
                log.exception("backend.damp() failed during trip")
        for fn in self._callbacks:
            try:
                fn(trip)
            except Exception:
                log.exception("safety trip callback failed")

    def rearm(self) -> None:
        """Clear a latched trip (explicit operator action); call move_to_default() before control."""
        with self._lock:
            if self._trip is not None:
                log.warning("safety re-armed after trip [%s]", self._trip.reason)
            self._trip = None
            self._fresh_at = self.clock() if self._state is not None else None
            self._armed_at = self.clock()

    def move_to_default(self, duration: float | None = None) -> bool:
        """Interpolate targets from the current pose to the default pose; False if it tripped."""
        cfg = self.config
        duration = cfg.ramp_s if duration is None else duration
        kp = np.asarray(cfg.ramp_kp if cfg.ramp_kp is not None else STIFFNESS, float)
        kd = np.asarray(cfg.ramp_kd if cfg.ramp_kd is not None else DAMPING, float)
        s = self.read_state()
        if s is None or self._trip is not None:
            return False
        q0 = s.dof_pos.copy()
        n = max(1, round(duration * cfg.rate_hz))
        log.info("moving to the default pose over %.1f s (max joint offset %.2f rad)", duration,
                 float(np.abs(self.default_pose - q0).max()))  # fmt: skip
        for i in range(1, n + 1):
            a = 0.5 - 0.5 * np.cos(np.pi * i / n)  # smooth start and stop
            self.send(JointCommand(q=q0 + a * (self.default_pose - q0), kp=kp, kd=kd))
            if self._trip is not None:
                return False
            self._wait(1.0 / cfg.rate_hz)
            self.read_state()
        return self._trip is None

    def clamp(self, c: JointCommand, state: RobotState) -> JointCommand:
        """Targets inside the joint limits and within the motor's torque reach from the current pose."""
        cfg = self.config
        kp = np.clip(np.asarray(c.kp, float), 0.0, cfg.kp_max)
        kd = np.clip(np.asarray(c.kd, float), 0.0, cfg.kd_max)
        tau = None if c.tau_ff is None else np.clip(np.asarray(c.tau_ff, float), -self.effort, self.effort)
        ff = np.zeros(NUM_DOF) if tau is None else tau
        q_raw = np.asarray(c.q, float)
        q = np.clip(q_raw, self.q_lo, self.q_hi)
        if np.any(q != q_raw):
            self.stats.clamped_position += 1
        cur = state.dof_pos
        safe_kp = np.maximum(kp, 1e-9)
        lo = np.where(kp > 0, cur + (-self.effort - ff) / safe_kp, -np.inf)
        hi = np.where(kp > 0, cur + (self.effort - ff) / safe_kp, np.inf)
        q_t = np.clip(q, lo, hi)
        if np.any(q_t != q):
            self.stats.clamped_torque += 1
        dq = None if c.dq is None else np.asarray(c.dq, float)
        return JointCommand(q=q_t, kp=kp, kd=kd, dq=dq, tau_ff=tau)

    # --- internals -------------------------------------------------------------------------
    def _observe(self, s: RobotState | None) -> None:
        now = self.clock()
        with self._lock:
            if s is not None and (self._state_time is None or s.time != self._state_time):
                self._state, self._state_time, self._fresh_at = s, s.time, now
                self._check_fall(s)
            self._check_fresh(now)

    def _check_fall(self, s: RobotState) -> None:
        cfg = self.config
        if self._trip is not None:
            return
        if not (_finite(s.base_quat) and _finite(s.dof_pos)):
            self.trip("bad_state", "non-finite values in the robot state")
            return
        tilt = pelvis_tilt(s.base_quat)
        if tilt > cfg.max_tilt:
            self.trip("fall", f"pelvis tilt {np.degrees(tilt):.0f} deg > {np.degrees(cfg.max_tilt):.0f} deg")
        elif s.root_pos is not None and s.root_pos[2] < cfg.min_height:
            self.trip("fall", f"pelvis height {s.root_pos[2]:.2f} m < {cfg.min_height:.2f} m")

    def _check_fresh(self, now: float | None = None) -> None:
        if self._trip is not None or self._armed_at is None:
            return
        now = self.clock() if now is None else now
        cfg = self.config
        if self._fresh_at is None:
            if now - self._armed_at > cfg.first_state_timeout_s:
                self.trip("no_state", f"no robot state for {now - self._armed_at:.2f} s after start")
        elif now - self._fresh_at > cfg.state_timeout_s:
            self.trip("state_timeout", f"state stream silent for {1e3 * (now - self._fresh_at):.0f} ms")

    def _watch(self) -> None:
        period = 1.0 / self.config.watchdog_hz
        while not self._stop.wait(period):
            try:
                self.read_state()
            except Exception as e:  # a backend that raises on read is as bad as a silent one
                self.trip("state_error", f"read_state raised {type(e).__name__}: {e}")

    def _wait(self, dt: float) -> None:
        advance = getattr(self.backend, "advance", None)
        if advance is not None:
            advance(dt)
        else:
            time.sleep(dt)


def _finite(x) -> bool:
    return x is None or bool(np.all(np.isfinite(np.asarray(x, dtype=np.float64))))

"""Assembles a run: generator (local or remote) + buffer + tracker + robot (sim or G1) + safety,
with the optional web page, HTTP API, stdin prompt and recorder. Used by `textop run` and `textop demo`."""

from __future__ import annotations

import logging
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from textop.errors import TextopError
from textop.runtime.buffer import MotionBuffer
from textop.runtime.commands import CommandBoard, CommandError
from textop.runtime.loop import ControlLoop, GeneratorWorker, LoopConfig

log = logging.getLogger(__name__)


@dataclass
class RunOptions:
    script: str | None = None  # "stand:2, walk forward:4": commands and their durations (s)
    duration: float | None = None  # s; default: the script's length, or until stopped
    realtime: bool = True
    headless: bool = False  # no stdin prompt
    record: str | None = None  # run folder
    model: str | None = None  # generator checkpoint; default: the bundled one
    generator: str | None = None  # tcp://HOST:PORT of `textop serve generator`
    token: str | None = None
    policy: str | None = None  # tracker ONNX; default: the bundled one
    controller: str = "auto"  # auto | tracker | hybrid (textop.runtime.controller)
    loco_prior: str = "ppo"  # the hybrid's walking policy: ppo | fastsac
    # m/s cap on the reference's planar speed (textop.runtime.governor). None: the controller's own top walking
    # speed (the hybrid's prior: 0.55 m/s; the tracker: no cap); 0: no cap.
    max_speed: float | None = None
    robot: str = "sim"  # sim | g1
    physics: str = "auto"  # on | off (kinematic preview) | auto: on when a tracker policy is available
    net: str | None = None  # network interface of the G1
    web: bool = False
    host: str = "127.0.0.1"
    port: int = 8080
    api_port: int | None = None
    ui_fps: float = 20.0  # 3D view updates per second
    seed: int = 0
    cfg_scale: float | None = None
    onset_boost: float | None = None  # a new gesture's guidance, times cfg_scale (textop.generator.stream.ONSET_BOOST)
    gesture_temperature: float | None = None  # scale of a gesture's noise (textop.generator.stream.GESTURE_TEMPERATURE)
    symmetric: bool = False  # sideless texts sampled mirror-symmetrically (textop.generator.symmetry)
    # Generator inference: onnx (default; ~3x faster per primitive than torch for the bundled model) | torch.
    backend: str = "onnx"
    initial_text: str = "stand"
    # Simulation only: this many seconds after a fall (safety trip "fall"), put the robot back standing at
    # the start and command "stand". 0 keeps it damped on the floor (scripted runs count falls honestly).
    respawn_s: float = 0.0
    quick_commands: tuple[str, ...] = field(default_factory=tuple)
    # Refuse commands whose nearest training text is less similar than this (textop.text.understand).
    understand: bool = True
    understand_threshold: float | None = None  # None: the calibrated default


def load_generator(opts: RunOptions):
    if opts.generator:
        from textop.runtime.remote import RemoteGenerator

        return RemoteGenerator(opts.generator, token=opts.token)
    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.stream import StreamingGenerator

    model = MotionGenerator.load(opts.model or bundled_model_path())
    if opts.backend == "torch":
        import torch

        # One thread: a primitive is a few small matmuls, and on a busy 2-core machine two OpenMP threads
        # thrash (measured 469 ms per primitive vs 19 ms with ONNX Runtime while a training job ran).
        torch.set_num_threads(1)
    return StreamingGenerator(model, seed=opts.seed, cfg_scale=opts.cfg_scale, backend=opts.backend,
                              symmetric=opts.symmetric, onset_boost=opts.onset_boost,
                              gesture_temperature=opts.gesture_temperature)  # fmt: skip


def resolve_physics(opts: RunOptions) -> bool:
    """Whether to simulate physics with a controller (True) or preview the reference kinematically."""
    from textop.runtime.controller import available_controllers

    if opts.physics not in ("auto", "on", "off"):
        raise ValueError(f"--physics must be auto, on or off, got {opts.physics!r}")
    if opts.robot == "g1" or opts.physics == "on":
        return True
    if opts.physics == "off":
        return False
    if available_controllers(opts.policy):
        return True
    log.warning("no controller is installed (no tracker policy, no locomotion prior): showing the generated motion "
                "kinematically, without physics")  # fmt: skip
    return False


def make_robot(opts: RunOptions, physics: bool = True, pose=None):
    """(safety-wrapped backend, in-process sim or None, lock-step advance or None)."""
    from textop.runtime.safety import SafetyConfig, SafetyLayer

    if not physics:
        from textop.runtime.kinematic import KinematicBackend

        kin = KinematicBackend(pose)
        return SafetyLayer(kin, SafetyConfig(ramp_s=0.0, watchdog_hz=0.0), clock=lambda: kin.time), None, kin.advance

    if opts.robot == "g1":
        if not opts.net:
            raise ValueError("--robot g1 needs --net IFACE (the network interface wired to the robot)")
        from textop.runtime.unitree import UnitreeG1Backend

        return SafetyLayer(UnitreeG1Backend(opts.net), SafetyConfig(ramp_s=3.0)), None, None
    if opts.robot != "sim":
        raise ValueError(f"--robot must be sim or g1, got {opts.robot!r}")
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.sim import build_model

    # Physics always steps in fixed sim-time increments from the control loop (4 x 5 ms per 50 Hz tick); in
    # real-time mode the loop paces those ticks on the wall clock. A late tick on a busy machine then slows
    # the run (the page shows the real-time factor) instead of leaving the controller behind a free-running
    # simulator thread. Safety watches the simulator's own clock.
    sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
    cfg = SafetyConfig(ramp_s=0.0, watchdog_hz=0.0, state_timeout_s=0.5)
    safety = SafetyLayer(sim, cfg, clock=lambda: sim.sim_time)
    return safety, sim, sim.advance


class PortError(TextopError, OSError):
    pass


def claim_port(host: str, port: int, flag: str) -> int:
    """``port`` if it can be bound on ``host`` (0: any free one, returned); PortError naming the flag if not."""
    import socket

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as e:
            raise PortError(f"{flag} {port}: cannot listen on {host}:{port} ({e.strerror or e}); another program "
                            f"(an earlier demo?) holds it: stop it, or pass {flag} N, or {flag} 0 for any free "
                            "port") from None  # fmt: skip
        return s.getsockname()[1]


def summary_text(summary: dict) -> str:
    """The end-of-run summary a person reads (the JSON is summary.json in the run folder)."""
    falls = [t for t in summary["safety_trips"] if t["reason"] == "fall"]
    trips = ", ".join(f"{t['reason']} at {t['time']:.1f} s" for t in summary["safety_trips"]) or "none"
    onsets = summary.get("onset_s") or []
    buf = summary["buffer"]
    lines = [
        f"run summary ({summary.get('controller')} controller): {summary['ticks'] / 50.0:.1f} s of robot time"
        + (f" in {summary['wall_s']:.1f} s of wall time ({summary['realtime_factor']:.2f}x real time)"
           if summary.get("realtime_factor") else "") + f", {len(falls)} fall(s); safety trips: {trips}",
        f"  robot travelled {summary.get('robot_travel_m', 0.0):.2f} m; "
        f"lowest pelvis {summary['min_pelvis_height_m']} m",
        "  command -> motion onset: " + (f"mean {np.mean(onsets):.2f} s, max {np.max(onsets):.2f} s over "
                                           f"{len(onsets)} command(s)" if onsets else "none measured"),
        f"  buffer: {buf['underruns']} underrun(s), {buf['synthetic_frames']} synthetic frame(s); late ticks "
        f"{summary['overruns']}",
        f"  generator {summary['generator_ms_mean']:.1f} ms/primitive (p99 {summary['generator_ms_p99']:.1f}); "
        f"controller {summary['tracker_ms_mean']:.2f} ms/tick (p99 {summary['tracker_ms_p99']:.2f})",
    ]  # fmt: skip
    return "\n".join(lines)


class Session:
    """One run, built from RunOptions; ``run()`` blocks until the script/duration ends or stop()."""

    def __init__(self, opts: RunOptions):
        from textop.generator.stream import default_pose_motion
        from textop.runtime.controller import make_controller, resolve_controller

        self.opts = opts
        self.board = CommandBoard(text=opts.initial_text)
        self.board.listeners.append(self._accepted)  # commands from script, stdin, web and API alike
        self.buffer = MotionBuffer()
        self.buffer.reset(default_pose_motion(3), text=opts.initial_text)  # the robot starts standing there
        self.physics = resolve_physics(opts)
        if self.physics:
            self.controller_name = resolve_controller(opts.controller, opts.policy)
            log.info("controller: %s%s", self.controller_name, " (auto: best-ranked installed)" if
                     opts.controller == "auto" else "")  # fmt: skip
            self.controller = make_controller(self.controller_name, opts.policy, loco_prior=opts.loco_prior)
        else:
            self.controller_name = "kinematic"
            from textop.runtime.kinematic import ReferenceFollower

            self.controller = ReferenceFollower()
        self.robot, self.sim, advance = make_robot(
            opts, self.physics, pose=lambda: self.buffer.frame(self.buffer.current)
        )
        self.generator = load_generator(opts)
        vocab = getattr(self.generator, "vocabulary", None)  # a local generator knows its training texts
        if opts.understand and vocab is not None:
            self.board.interpreter = lambda text: vocab.understand(text, opts.understand_threshold)
        limit = getattr(self.controller, "max_speed", None) if opts.max_speed is None else opts.max_speed
        self.max_speed = limit or None  # None: no cap (the tracker, `--max-speed 0`)
        governor = None
        if self.max_speed:
            from textop.runtime.governor import SpeedGovernor

            envelope = getattr(self.controller, "envelope", None) if opts.max_speed is None else None
            governor = SpeedGovernor(self.max_speed, envelope)
            limit = (f"{self.max_speed:.2f} m/s" if envelope is None else f"{envelope.forward:.2f} m/s forward, "
                     f"{envelope.backward:.2f} backward, {envelope.sideways:.2f} sideways")  # fmt: skip
            why = "the controller's measured envelope" if opts.max_speed is None else "--max-speed"
            log.info("reference speed limited to %s (%s; --max-speed 0 lifts it)", limit, why)
        self.worker = GeneratorWorker(self.generator, self.buffer, self.board, seed=opts.seed, governor=governor)
        self.loop = ControlLoop(self.worker, self.controller, self.robot,
                                LoopConfig(realtime=opts.realtime, seed=opts.seed, reanchor=self.physics),
                                advance=advance)  # fmt: skip
        self.schedule = _schedule(opts.script)
        self.recorder = None
        self.ui = self.api = None
        self.events: list[dict] = []
        self.min_pelvis = np.inf
        self.travel_m, self._last_xy = 0.0, None
        self._clock: list[tuple[float, float]] = []  # (wall, robot time) samples: the real-time factor
        self.robot.on_trip(lambda trip: self.event("safety_trip", reason=trip.reason, detail=trip.detail))
        self.robot.on_trip(self._block_commands)
        self._release_requested = False
        self.loop.hooks.append(self._maybe_release)
        if opts.record:
            from textop.runtime.recorder import Recorder
            from textop.runtime.replay import recording_row

            self.recorder = Recorder(opts.record, config={k: v for k, v in vars(opts).items()})
            self.loop.hooks.append(lambda info: self.recorder.tick(**recording_row(info)))
        self.loop.hooks.append(self._watch)
        self._respawn_at: float | None = None
        if opts.respawn_s > 0 and self.sim is not None:
            self.robot.on_trip(self._fell)
            self.loop.hooks.append(self._maybe_respawn)
        self.event("controller", name=self.controller_name, requested=opts.controller, max_speed=self.max_speed)
        self.event("command", seq=0, text=opts.initial_text, source="initial")

    # ------------------------------------------------------------------ events and hooks
    def event(self, kind: str, **data) -> None:
        self.events.append({"kind": kind, **data})
        if self.recorder is not None:
            robot_s = round(self.loop.stats.ticks / self.loop.config.fps, 3) if hasattr(self, "loop") else 0.0
            self.recorder.event(kind, robot_s=robot_s, **data)
        if kind in ("safety_trip",):
            log.warning("%s: %s", kind, data)

    def submit(self, text: str, source: str) -> None:
        try:
            self.board.submit(text, source=source)
        except CommandError as e:
            log.error("command refused: %s", e)
            self.event("command_refused", text=str(text)[:80], error=str(e), source=source)

    def _accepted(self, cmd) -> None:
        log.info("command #%d: %s (%s)", cmd.seq, cmd.describe(), cmd.source)
        self.event("command", seq=cmd.seq, text=cmd.text, source=cmd.source, understood_as=cmd.understood_as,
                   similarity=cmd.similarity)  # fmt: skip

    def _watch(self, info: dict) -> None:
        state = info["state"]
        if state.root_pos is not None:
            self.min_pelvis = min(self.min_pelvis, float(state.root_pos[2]))
            if info["tick"] % 25 == 0:  # path length at 2 Hz: the pelvis's sway in place is not travel
                xy = np.asarray(state.root_pos[:2], dtype=float)
                if self._last_xy is not None:
                    self.travel_m += float(np.linalg.norm(xy - self._last_xy))
                self._last_xy = xy
        if info["tick"] % 25 == 0:
            self._clock.append((time.monotonic(), info["time"]))
            del self._clock[:-5]
        if self.ui is not None and info["tick"] % 5 == 0:
            ms = self.worker.step_ms[-20:]
            onsets = self.loop.stats.onsets_s
            self.ui.set_stats({"time": info["time"], "tracker_ms": info["tracker_ms"],
                               "generator_ms": float(np.mean(ms)) if ms else float("nan"),
                               "ahead": info["buffer"]["ahead"], "underruns": info["buffer"]["underruns"],
                               "onset_s": onsets[-1] if onsets else float("nan"),
                               "safety": self.robot.tripped.reason if self.robot.tripped else "ok",
                               "stopped": self.board.blocked, "realtime_factor": self.realtime_factor()})  # fmt: skip

    def realtime_factor(self) -> float:
        """Robot seconds per wall second over the last ~2 s (1 = real time; < 1: the machine is too busy)."""
        if len(self._clock) < 2:
            return float("nan")
        (w0, t0), (w1, t1) = self._clock[0], self._clock[-1]
        return (t1 - t0) / max(w1 - w0, 1e-9)

    def _block_commands(self, trip) -> None:
        how = ("press Release on the page or POST /release to stand it up again" if self.sim is not None else
               "restart the run to re-arm the robot (it stands up through the start ramp)")  # fmt: skip
        self.board.blocked = f"the robot is stopped ({trip.reason}: {trip.detail}); {how}"

    def release(self) -> None:
        """Release an e-stop (or any trip): in simulation the robot is stood up at the start and commands are
        accepted again (between two ticks); a real robot is re-armed only by restarting the run."""
        if self.robot.tripped is None:
            raise CommandError("the robot is not stopped; nothing to release")
        if self.sim is None:
            raise CommandError("a real robot is re-armed by restarting the run (it stands up through the start ramp)")
        self._release_requested = True

    def _maybe_release(self, info: dict) -> None:
        if self._release_requested:
            self._release_requested = False
            self._stand_up_again(info, "release")

    def _fell(self, trip) -> None:
        if trip.reason == "fall":
            self._respawn_at = self.loop.stats.ticks / self.loop.config.fps + self.opts.respawn_s

    def _maybe_respawn(self, info: dict) -> None:
        """Between two ticks of the loop thread: robot, reference and tracker back to the standing start."""
        if self._respawn_at is None or info["time"] < self._respawn_at:
            return
        self._respawn_at = None
        self._stand_up_again(info, "respawn")
        log.warning("respawned the simulated robot standing at the start (%.1f s after the fall)", self.opts.respawn_s)

    def _stand_up_again(self, info: dict, why: str) -> None:
        """Sim only, between two ticks: robot, reference and controller back to the standing start, "stand"."""
        from textop.generator.stream import default_pose_motion

        self.sim.reset()
        self.buffer.reset(default_pose_motion(3), text="stand")
        self.robot.rearm()
        self.board.blocked = None
        state = self.robot.read_state()
        if self.loop.anchor is not None:
            self.loop.anchor.reset()
        self.controller.reset(state, self.loop.reference(state))
        self.submit("stand", why)
        self.event(why, time=info["time"])

    def _script_until(self):
        starts = np.cumsum([0.0] + [d for _, d in self.schedule])
        state = {"i": 0}

        def until(t: float) -> bool:
            while state["i"] < len(self.schedule) and t + 1e-9 >= starts[state["i"]]:
                self.submit(self.schedule[state["i"]][0], "script")
                state["i"] += 1
            return False

        if self.schedule:
            until(0.0)
        return until, float(starts[-1]) if self.schedule else None

    def _prompt(self) -> None:
        """Interactive stdin: each line is a command; 'q' stops, 'e' is an e-stop."""
        print("type a command and Enter (e = e-stop, q = quit)", flush=True)
        for line in sys.stdin:
            line = line.strip()
            if line in ("q", "quit", "exit"):
                self.loop.stop()
                return
            if line in ("e", "estop"):
                self.robot.estop("keyboard")
                continue
            if line:
                self.submit(line, "stdin")

    # ------------------------------------------------------------------ run
    def start_interfaces(self) -> None:
        opts = self.opts
        # Both ports checked before either server starts: a taken port is a one-line error, nothing half up.
        if opts.web:
            opts.port = claim_port(opts.host, opts.port, "--port")
        if opts.api_port is not None:
            opts.api_port = claim_port(opts.host, opts.api_port, "--api-port")
            if opts.web and opts.api_port == opts.port:
                raise PortError(f"--api-port {opts.api_port} is the web page's --port; choose another")
        if opts.web:
            from textop.runtime.web import QUICK_COMMANDS, WebUI

            self.ui = WebUI(self.board, host=opts.host, port=opts.port,
                            quick_commands=opts.quick_commands or QUICK_COMMANDS,
                            on_estop=self.robot.estop, on_stop=self.loop.stop, fps=opts.ui_fps,
                            on_release=self.release)  # fmt: skip
            self.loop.hooks.append(self.ui.hook)
            log.info("web page: %s", self.ui.url)
        if opts.api_port is not None:
            from textop.runtime.api import ApiServer

            self.api = ApiServer(self.board, host=opts.host, port=opts.api_port, token=opts.token,
                                 status=self.status, estop=self.robot.estop, release=self.release).start()  # fmt: skip
        if not opts.headless and sys.stdin is not None and sys.stdin.isatty():
            threading.Thread(target=self._prompt, name="stdin", daemon=True).start()

    def status(self) -> dict:
        return {"buffer": self.buffer.stats(), "loop": self.loop.stats.summary(),
                "command": self.board.current().text,
                "safety": self.robot.tripped.reason if self.robot.tripped else "ok"}  # fmt: skip

    def run(self) -> dict:
        self.start_interfaces()
        until, script_len = self._script_until()
        duration = self.opts.duration if self.opts.duration is not None else script_len
        restore = self._stop_on_signals()
        t0 = time.monotonic()
        try:
            stats = self.loop.run(duration_s=duration, until=until)
        finally:
            restore()
            self.close()
        self.wall_s = time.monotonic() - t0
        return self.summary(stats)

    def _stop_on_signals(self):
        """Ctrl-C and SIGTERM end the run between two ticks: damping, recording closed, summary written."""
        import signal

        if threading.current_thread() is not threading.main_thread():
            return lambda: None

        def stop(signum, frame):
            name = signal.Signals(signum).name
            log.warning("%s: stopping the run (robot to damping, recording closed)", name)
            self.event("stopped", signal=name)
            self.loop.stop()

        old = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
        return lambda: [signal.signal(sig, handler) for sig, handler in old.items()]

    def summary(self, stats) -> dict:
        ms = self.worker.step_ms
        wall = getattr(self, "wall_s", float("nan"))
        out = {
            "controller": self.controller_name,
            "max_speed": self.max_speed,
            "speed_limited_s": self.worker.governor.limited_frames / self.loop.config.fps
            if self.worker.governor is not None
            else 0.0,
            "wall_s": round(wall, 2),  # wall clock; every other time here is robot (simulation) time
            "realtime_factor": round(stats.ticks / self.loop.config.fps / max(wall, 1e-9), 3)
            if self.opts.realtime
            else None,
            **stats.summary(),
            "generator_ms_mean": float(np.mean(ms)) if ms else float("nan"),
            "generator_ms_p99": float(np.percentile(ms, 99)) if ms else float("nan"),
            "buffer": self.buffer.stats(),
            "min_pelvis_height_m": None if not np.isfinite(self.min_pelvis) else round(self.min_pelvis, 3),
            "robot_travel_m": round(self.travel_m, 3),
            "safety_trips": [vars(t) for t in self.robot.stats.trips],
            "commands": [e for e in self.events if e["kind"] == "command"],
        }
        if self.opts.record:
            from textop.runtime.recorder import write_json

            write_json(Path(self.opts.record) / "summary.json", out)
        return out

    def close(self) -> None:
        for part in (self.ui, self.api):
            if part is not None:
                part.close()
        if self.recorder is not None:
            self.recorder.close()
        self.robot.close()


def _schedule(script: str | None):
    if not script:
        return []
    from textop.generator.schedule import parse_schedule

    return parse_schedule(script)

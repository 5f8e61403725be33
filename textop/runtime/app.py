"""Assembles a run: generator (local or remote) + buffer + tracker + robot (sim or G1) + safety,
with the optional web page, HTTP API, stdin prompt and recorder. Used by `textop run` and `textop demo`.

The session's parts live by role: options (RunOptions), assemble (generator, physics, robot), interfaces
(web, API, stdin), recovery (e-stop release, respawn), report (summary), ports; their names stay importable here.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from textop.motion.default_pose import default_pose_motion
from textop.runtime.assemble import load_generator, make_robot, resolve_physics  # noqa: F401 (re-exported)
from textop.runtime.assemble import schedule as _schedule
from textop.runtime.buffer import MotionBuffer
from textop.runtime.commands import CommandBoard, CommandError
from textop.runtime.interfaces import Interfaces
from textop.runtime.loop import ControlLoop, GeneratorWorker, LoopConfig
from textop.runtime.options import RunOptions
from textop.runtime.ports import PortError, claim_port  # noqa: F401 (re-exported)
from textop.runtime.recovery import Recovery
from textop.runtime.report import RunReport, summary_text  # noqa: F401 (re-exported)

log = logging.getLogger(__name__)


class Session(Recovery, Interfaces, RunReport):
    """One run, built from RunOptions; ``run()`` blocks until the script/duration ends or stop()."""

    def __init__(self, opts: RunOptions):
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

    # ------------------------------------------------------------------ run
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

    def close(self) -> None:
        for part in (self.ui, self.api):
            if part is not None:
                part.close()
        if self.recorder is not None:
            self.recorder.close()
        self.robot.close()

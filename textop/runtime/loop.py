"""The control loop: generator worker -> motion buffer -> controller (tracker) at 50 Hz -> robot backend.

The generator is anything with ``reset(motion)`` and ``step(text) -> primitive with .motion`` — the
in-process StreamingGenerator or a network client. The controller maps (robot state, reference
window) to joint commands. In real-time mode the worker runs in its own thread and the loop keeps
a wall clock; otherwise everything runs in lock-step (reproducible, as fast as the CPU allows).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from textop.robot.state import JointCommand, ReferenceWindow, RobotState
from textop.runtime.anchor import ReferenceAnchor
from textop.runtime.backend import RobotBackend
from textop.runtime.buffer import MotionBuffer
from textop.runtime.commands import CommandBoard
from textop.runtime.governor import SpeedGovernor

log = logging.getLogger(__name__)


class Generator(Protocol):
    def reset(self, initial=None, seed=None) -> None: ...

    def step(self, text: str): ...


class Controller(Protocol):
    window: int  # reference frames it observes

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None: ...

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand: ...


@dataclass
class LoopConfig:
    fps: float = 50.0
    realtime: bool = True
    lead_frames: int = 16  # the generator keeps this many frames queued (2 primitives)
    seed: int = 0
    # Map the reference onto the robot's planar pose when each new command starts (textop.runtime.anchor): a
    # robot that trailed its reference does not walk the gap off under the next command.
    reanchor: bool = True


class GeneratorWorker:
    """Keeps the buffer ``lead_frames`` ahead under the current command; restarts on text or tail change."""

    def __init__(self, generator: Generator, buffer: MotionBuffer, board: CommandBoard, lead_frames: int = 16,
                 seed: int = 0, governor: SpeedGovernor | None = None, keep: int | None = None):  # fmt: skip
        """``governor`` limits the reference's speed to what the controller can walk (None: as generated);
        ``keep``: queued frames kept when the text changes (None: the buffer's default; the loop sets the
        controller's window)."""
        self.generator, self.buffer, self.board = generator, buffer, board
        self.governor = governor
        self.keep = keep
        self.lead_frames = lead_frames
        self.seed = seed
        self._seq = board.current().seq
        self._epoch = None
        self.step_ms: list[float] = []
        self.errors = 0
        self.alive = True
        self._stop = threading.Event()
        self._wake = threading.Event()  # a new command: produce now, not at the next poll
        board.listeners.append(lambda cmd: self._wake.set())
        self._thread: threading.Thread | None = None

    def produce(self) -> bool:
        """Generate one primitive if the buffer needs it; False if nothing was needed or it failed."""
        cmd = self.board.current()
        if cmd.seq != self._seq:  # new text: drop what was queued under the old one
            self._seq = cmd.seq
            self.buffer.drop_queued(self.keep)
        if self.buffer.ahead() >= self.lead_frames and self._epoch == self.buffer.epoch:
            return False
        try:
            if self._epoch != self.buffer.epoch:
                epoch = self.buffer.epoch
                tail = self.buffer.tail(3)
                self.generator.reset(tail, seed=self.seed + epoch)
                if self.governor is not None:
                    self.governor.reset(tail)
                self._epoch = epoch
            t0 = time.perf_counter()
            prim = self.generator.step(cmd.text)
            self.step_ms.append((time.perf_counter() - t0) * 1e3)
        except Exception as e:  # link loss, server error: the buffer covers with its underrun frames
            self.errors += 1
            self._epoch = None
            if self.errors == 1 or self.errors % 50 == 0:
                log.error("generator failed (%s: %s); holding/standing until it recovers", type(e).__name__, e)
            return False
        motion = prim.motion if self.governor is None else self.governor(prim.motion)
        if not self.buffer.append(motion, cmd.text, self._epoch, seq=cmd.seq):
            self._epoch = None  # the tail changed meanwhile (text change/underrun): regenerate
            return False
        if self.errors:
            log.info("generator recovered after %d failed call(s)", self.errors)
            self.errors = 0
        return True

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="generator-worker", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            if not self.produce():
                self._wake.wait(0.004 if not self.errors else 0.1)
                self._wake.clear()
        self.alive = False

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)


@dataclass
class LoopStats:
    ticks: int = 0
    tracker_ms: list[float] = field(default_factory=list)
    tick_ms: list[float] = field(default_factory=list)
    overruns: int = 0
    onsets_s: list[float] = field(default_factory=list)
    onset_texts: list[str] = field(default_factory=list)  # the command of each onset

    def summary(self) -> dict:
        def pct(x, q):
            return float(np.percentile(x, q)) if len(x) else float("nan")

        return {
            "ticks": self.ticks,
            "tracker_ms_mean": float(np.mean(self.tracker_ms)) if self.tracker_ms else float("nan"),
            "tracker_ms_p99": pct(self.tracker_ms, 99),
            "tick_ms_p99": pct(self.tick_ms, 99),
            "overruns": self.overruns,
            "onset_s": self.onsets_s,
        }


class ControlLoop:
    """Runs the 50 Hz loop; ``on_tick(info)`` hooks (recorder, UI) see every tick."""

    def __init__(self, worker: GeneratorWorker, controller: Controller, backend: RobotBackend,
                 config: LoopConfig | None = None, advance=None):  # fmt: skip
        """``advance(dt)`` steps an in-process simulator in lock-step with the loop; leave it None for
        backends on their own clock (a real robot, a simulator thread)."""
        self.worker, self.controller, self.backend = worker, controller, backend
        self.advance = advance
        self.buffer, self.board = worker.buffer, worker.board
        self.config = config or LoopConfig()
        self.stats = LoopStats()
        self.hooks: list = []
        self._stop = threading.Event()
        self._onset_seq = 0  # the last command whose onset was measured
        self.anchor = ReferenceAnchor() if self.config.reanchor else None
        if worker.keep is None:  # a new command keeps just the frames the controller reads
            worker.keep = controller.window

    def reference(self, state: RobotState) -> ReferenceWindow:
        """The controller's window of the buffer, mapped onto the robot (when re-anchoring)."""
        ref = self.buffer.window(self.controller.window)
        return ref if self.anchor is None else self.anchor(ref, state)

    def stop(self) -> None:
        self._stop.set()

    def run(self, duration_s: float | None = None, until=None) -> LoopStats:
        """Run for ``duration_s`` (None: until stop()) ; ``until(t)`` may end it early too."""
        cfg = self.config
        dt = 1.0 / cfg.fps
        self.backend.start()
        state = self._wait_state()
        if cfg.realtime:
            self.worker.start()
            t_wait = time.monotonic() + 2.0  # let the first primitives arrive before the clock starts
            while self.buffer.ahead() < self.controller.window + 1 and time.monotonic() < t_wait:
                time.sleep(0.002)
        else:
            self._fill()
        self.controller.reset(state, self.reference(state))
        t_start = time.perf_counter()
        next_tick = t_start
        n_ticks = None if duration_s is None else int(round(duration_s * cfg.fps))
        try:
            while not self._stop.is_set() and (n_ticks is None or self.stats.ticks < n_ticks):
                t0 = time.perf_counter()
                if not cfg.realtime:
                    self._fill()
                state = self.backend.read_state() or state
                ref = self.reference(state)
                t1 = time.perf_counter()
                command = self.controller.act(state, ref)
                tracker_ms = (time.perf_counter() - t1) * 1e3
                self.backend.send(command)
                if self.advance is not None:
                    self.advance(dt)
                self._track_onset(ref)
                info = {"tick": self.stats.ticks, "time": self.stats.ticks * dt, "state": state, "ref": ref,
                        "command": command, "tracker_ms": tracker_ms, "buffer": self.buffer.stats()}  # fmt: skip
                for hook in self.hooks:
                    hook(info)
                self.buffer.advance()
                self.stats.ticks += 1
                self.stats.tracker_ms.append(tracker_ms)
                self.stats.tick_ms.append((time.perf_counter() - t0) * 1e3)
                if until is not None and until(self.stats.ticks * dt):
                    break
                if cfg.realtime:
                    next_tick += dt
                    delay = next_tick - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                    else:
                        self.stats.overruns += 1
                        if delay < -0.1:  # far behind: re-anchor instead of bursting
                            next_tick = time.perf_counter()
        finally:
            self.worker.stop()
        return self.stats

    def _fill(self) -> None:
        """Lock-step mode: generate until the buffer covers the lead."""
        for _ in range(8):
            if not self.worker.produce():
                break

    def _wait_state(self, timeout: float = 2.0) -> RobotState:
        t_end = time.monotonic() + timeout
        while True:
            state = self.backend.read_state()
            if state is not None:
                return state
            if time.monotonic() > t_end:
                raise TimeoutError("no robot state received within 2 s")
            time.sleep(0.005)

    def _track_onset(self, ref: ReferenceWindow) -> None:
        """Command -> motion onset: submit time to the first executed frame generated under the new text."""
        cmd = self.board.current()
        if cmd.seq > self._onset_seq and ref.seqs[0] == cmd.seq and not ref.synthetic[0]:
            self.stats.onsets_s.append(time.monotonic() - cmd.submitted)
            self.stats.onset_texts.append(cmd.text)
            self._onset_seq = cmd.seq

"""The reference-motion buffer between the generator (producer, 8 frames at a time) and the tracker
(consumer, one 50 Hz frame per tick, reading a short future window).

Text changes drop the queued frames beyond a small margin so the robot reacts within a primitive.
When the producer falls behind (slow, dead or disconnected), the buffer synthesises frames itself:
it holds the last frame, then eases to the standing pose — the reference never jumps. Every change
of the tail that the producer did not make bumps ``epoch``, telling it to restart from ``tail()``.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from textop.geometry import quat_from_euler, quat_to_euler, slerp
from textop.motion.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT
from textop.robot.state import ReferenceWindow


@dataclass
class BufferConfig:
    fps: float = 50.0
    hold_s: float = 0.2  # on underrun: hold the last frame this long...
    ease_s: float = 0.6  # ...then ease to standing over this long (standing within hold + ease <= 1 s)
    # Queued frames kept when the text changes, unless the worker says otherwise (it keeps the controller's window:
    # the new primitive then has two ticks to arrive, and the command moves the robot (keep + 2) ticks after it
    # was typed).
    keep_on_text_change: int = 5
    max_past: int = 500  # past frames kept for history/recording access


class MotionBuffer:
    def __init__(self, config: BufferConfig | None = None):
        self.config = config or BufferConfig()
        self._lock = threading.Lock()
        self.epoch = 0
        self.underruns = 0  # underrun events (entering the synthetic hold)
        self.synthetic_frames = 0
        self.dropped_frames = 0

    # ------------------------------------------------------------------ setup
    def reset(self, motion: Motion, text: str = "") -> None:
        """Seed with the frames of ``motion``; the current frame is its last one."""
        with self._lock:
            self._start = 0  # absolute index of _pos[0]
            self._pos = [p for p in motion.root_pos]
            self._quat = [q for q in motion.root_quat]
            self._dof = [d for d in motion.dof_pos]
            self._text = [text] * motion.num_frames
            self._seq = [-1] * motion.num_frames
            self._synth = [False] * motion.num_frames
            self.current = motion.num_frames - 1
            self._underrun_len = 0
            self.epoch += 1

    @property
    def end(self) -> int:
        """Absolute index one past the last frame held."""
        return self._start + len(self._pos)

    def ahead(self) -> int:
        """Frames queued after the current one."""
        with self._lock:
            return self.end - 1 - self.current

    # ------------------------------------------------------------------ producer side
    def tail(self, n: int = 3) -> Motion:
        """The last ``n`` frames as a Motion: where the producer continues from."""
        with self._lock:
            sl = slice(len(self._pos) - n, len(self._pos))
            return Motion(
                fps=self.config.fps,
                root_pos=np.array(self._pos[sl]),
                root_quat=np.array(self._quat[sl]),
                dof_pos=np.array(self._dof[sl]),
                source="buffer",
            )

    def append(self, motion: Motion, text: str, epoch: int, seq: int = -1) -> bool:
        """Queue frames made from the tail seen at ``epoch``; refused (False) if the tail changed since."""
        with self._lock:
            if epoch != self.epoch:
                return False
            self._pos.extend(motion.root_pos)
            self._quat.extend(motion.root_quat)
            self._dof.extend(motion.dof_pos)
            self._text.extend([text] * motion.num_frames)
            self._seq.extend([seq] * motion.num_frames)
            self._synth.extend([False] * motion.num_frames)
            return True

    def drop_queued(self, keep: int | None = None) -> int:
        """Drop frames more than ``keep`` after the current one (text changed); returns how many."""
        keep = self.config.keep_on_text_change if keep is None else keep
        with self._lock:
            cut = self.current + 1 + keep - self._start
            n = max(0, len(self._pos) - cut)
            if n:
                for lst in (self._pos, self._quat, self._dof, self._text, self._seq, self._synth):
                    del lst[cut:]
                self.dropped_frames += n
            self.epoch += 1
            return n

    # ------------------------------------------------------------------ consumer side
    def advance(self) -> int:
        """Move to the next frame (synthesising one on underrun); returns its absolute index."""
        with self._lock:
            self.current += 1
            self._ensure(self.current)
            self._trim()
            return self.current

    def window(self, n: int = 5) -> ReferenceWindow:
        """Frames [current, current + n), synthesising the missing ones. Joint velocities by central differences,
        one-sided at the oldest frame held and at the newest (whose successor need not have arrived: waiting for
        it cost every command a tick of onset)."""
        with self._lock:
            self._ensure(self.current + n - 1)
            a = self.current - self._start
            sl = slice(a, a + n)
            dof = np.array(self._dof[sl])
            held = len(self._dof) - a  # frames from the current one on
            nxt = np.array(self._dof[a + 1 : a + n + 1]).reshape(-1, dof.shape[1])
            if held <= n:  # the newest frame's successor is not here yet
                nxt = np.concatenate([nxt, dof[-1:]])
            prv = np.array(self._dof[max(a - 1, 0) : a + n - 1]) if a > 0 else np.concatenate([dof[:1], dof[:-1]])
            span = np.full((n, 1), 2.0 / self.config.fps)
            if a == 0:
                span[0] = 1.0 / self.config.fps
            if held <= n:
                span[-1] = 1.0 / self.config.fps
            return ReferenceWindow(
                index=self.current,
                root_pos=np.array(self._pos[sl]),
                root_quat=np.array(self._quat[sl]),
                dof_pos=dof,
                dof_vel=(nxt - prv) / span,
                texts=list(self._text[sl]),
                seqs=list(self._seq[sl]),
                synthetic=np.array(self._synth[sl]),
            )

    def frame(self, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, bool]:
        """(root_pos, root_quat, dof_pos, text, synthetic) of an absolute frame still held."""
        with self._lock:
            i = index - self._start
            if not 0 <= i < len(self._pos):
                raise IndexError(f"frame {index} not in buffer [{self._start}, {self.end})")
            return self._pos[i], self._quat[i], self._dof[i], self._text[i], self._synth[i]

    # ------------------------------------------------------------------ internals (lock held)
    def _ensure(self, index: int) -> None:
        while self.end <= index:
            self._synthesise()

    def _synthesise(self) -> None:
        """One underrun frame: hold the last frame, then ease (smoothstep) to standing in place."""
        cfg = self.config
        if not self._synth[-1]:
            self.underruns += 1
            self._underrun_len = 0
            self._hold = (self._pos[-1].copy(), self._quat[-1].copy(), self._dof[-1].copy())
            self.epoch += 1
        k = self._underrun_len
        hold_n, ease_n = int(round(cfg.hold_s * cfg.fps)), max(1, int(round(cfg.ease_s * cfg.fps)))
        pos, quat, dof = self._hold
        s = float(np.clip((k + 1 - hold_n) / ease_n, 0.0, 1.0))
        s = s * s * (3 - 2 * s)
        yaw = quat_to_euler(quat)[2]
        stand_quat = quat_from_euler(np.float64(0.0), np.float64(0.0), np.float64(yaw))
        stand_pos = np.array([pos[0], pos[1], DEFAULT_ROOT_HEIGHT])
        self._pos.append((1 - s) * pos + s * stand_pos)
        self._quat.append(slerp(quat[None], stand_quat[None], np.array([s]))[0])
        self._dof.append((1 - s) * dof + s * DEFAULT_DOF_POS)
        self._text.append(self._text[-1])
        self._seq.append(self._seq[-1])
        self._synth.append(True)
        self._underrun_len += 1
        self.synthetic_frames += 1

    def _trim(self) -> None:
        excess = (self.current - self._start) - self.config.max_past
        if excess > 0:
            for lst in (self._pos, self._quat, self._dof, self._text, self._seq, self._synth):
                del lst[:excess]
            self._start += excess

    def stats(self) -> dict:
        with self._lock:
            return {
                "current": self.current,
                "ahead": self.end - 1 - self.current,
                "underruns": self.underruns,
                "synthetic_frames": self.synthetic_frames,
                "dropped_frames": self.dropped_frames,
                "epoch": self.epoch,
            }

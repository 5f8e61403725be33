"""Reference motions for the tracker: many clips concatenated, with FK and velocities precomputed.

Start frames are drawn by adaptive sampling (BeyondMimic): the library is cut into 1-s bins; a bin's
failure count is an EMA of terminations that happened inside it, and bins are drawn in proportion
to that count plus a uniform share, so the policy practises where it falls.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from textop.geometry import quat_conj, quat_mul, quat_to_axis_angle
from textop.motion import Motion
from textop.robot import fk_mujoco

log = logging.getLogger(__name__)


@dataclass
class Clip:
    name: str
    start: int  # first row in the library arrays
    length: int


def _velocities(pos: np.ndarray, quat: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference linear and angular (world) velocities along axis 0."""
    lin = np.gradient(pos, dt, axis=0) if len(pos) > 1 else np.zeros_like(pos)
    ang = np.zeros_like(pos)
    if len(quat) > 2:
        ang[1:-1] = quat_to_axis_angle(quat_mul(quat[2:], quat_conj(quat[:-2]))) / (2 * dt)
        ang[0], ang[-1] = ang[1], ang[-2]
    elif len(quat) == 2:
        ang[:] = quat_to_axis_angle(quat_mul(quat[1:], quat_conj(quat[:1]))) / dt
    return lin, ang


class MotionLibrary:
    """All clips' reference quantities as flat arrays (rows = frames at the policy rate)."""

    def __init__(self, motions: list[tuple[str, Motion]], fps: float = 50.0):
        if not motions:
            raise ValueError("the motion library needs at least one motion")
        dt = 1.0 / fps
        parts: dict[str, list[np.ndarray]] = {k: [] for k in self.FIELDS}
        self.clips: list[Clip] = []
        row = 0
        for name, m in motions:
            if abs(m.fps - fps) > 1e-6:
                raise ValueError(f"motion {name!r} is at {m.fps} Hz; the tracker needs {fps} Hz (resample on import)")
            if m.num_frames < 2:
                raise ValueError(f"motion {name!r} has {m.num_frames} frame(s); need at least 2")
            bpos, bquat = fk_mujoco(m.root_pos, m.root_quat, m.dof_pos)
            lin, ang = _velocities(bpos, bquat, dt)
            parts["dof_pos"].append(m.dof_pos)
            parts["dof_vel"].append(np.gradient(m.dof_pos, dt, axis=0))
            parts["body_pos"].append(bpos)
            parts["body_quat"].append(bquat)
            parts["body_lin_vel"].append(lin)
            parts["body_ang_vel"].append(ang)
            self.clips.append(Clip(name, row, m.num_frames))
            row += m.num_frames
        for k, v in parts.items():
            setattr(self, k, np.concatenate(v).astype(np.float32))
        self.fps = fps
        self.num_frames = row
        self.clip_start = np.array([c.start for c in self.clips], dtype=np.int64)
        self.clip_length = np.array([c.length for c in self.clips], dtype=np.int64)

    FIELDS = ("dof_pos", "dof_vel", "body_pos", "body_quat", "body_lin_vel", "body_ang_vel")

    @property
    def num_clips(self) -> int:
        return len(self.clips)

    @property
    def duration_s(self) -> float:
        return float(self.num_frames / self.fps)

    def rows(self, clip: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """Library row of (clip, frame), frame clamped to the clip (the last frame holds)."""
        frame = np.clip(frame, 0, self.clip_length[clip] - 1)
        return self.clip_start[clip] + frame

    def frame(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Reference quantities (float64) at library rows of any shape."""
        return {k: getattr(self, k)[rows].astype(np.float64) for k in self.FIELDS}

    @classmethod
    def from_paths(cls, paths, fps: float = 50.0) -> MotionLibrary:
        """Load every motion under files/directories (npz, csv, pkl: whatever textop.motion.io reads)."""
        motions = [(name, m) for name, m, _ in read_motion_paths(paths)]
        log.info("motion library: %d clips, %.1f min", len(motions), sum(m.duration for _, m in motions) / 60)
        return cls(motions, fps=fps)


def read_motion_paths(paths) -> list[tuple[str, Motion, Path]]:
    """(name, Motion at 50 Hz, source file) for every readable motion under files/directories."""
    from textop.motion.io import files_below, read_motions

    files: list[Path] = []
    for p in map(Path, [paths] if isinstance(paths, (str, Path)) else paths):
        if p.is_dir():
            files += [f for f in files_below(p) if not f.name.startswith(".")]
        elif p.is_file():
            files.append(p)
        else:
            raise FileNotFoundError(f"no motion file or directory at {p}")
    out = []
    for f in files:
        try:
            out += [(name, m, f) for name, m in read_motions(f)]
        except Exception as e:  # unreadable extras in a folder (README, json) are skipped, with a note
            log.warning("skipping %s: %s", f, e)
    if not out:
        raise FileNotFoundError(f"no readable motions in {paths}")
    return out


class AdaptiveSampler:
    """Start-frame sampler over the library's 1-s bins (modes: adaptive, uniform, start)."""

    def __init__(self, lib: MotionLibrary, mode: str = "adaptive", bin_s: float = 1.0, ema: float = 0.001,
                 uniform_ratio: float = 0.1):  # fmt: skip
        if mode not in ("adaptive", "uniform", "start"):
            raise ValueError(f"sampling mode must be adaptive, uniform or start, got {mode!r}")
        self.lib, self.mode, self.ema, self.uniform_ratio = lib, mode, ema, uniform_ratio
        self.bin_frames = max(1, int(round(bin_s * lib.fps)))
        clip, start, length = [], [], []
        for c, n in enumerate(lib.clip_length):
            for b in range(int(n // self.bin_frames) + 1):
                s = b * self.bin_frames
                if s >= n - 1 and b > 0:
                    break
                clip.append(c)
                start.append(s)
                length.append(min(self.bin_frames, max(1, n - 1 - s)))
        self.bin_clip = np.array(clip)
        self.bin_start = np.array(start)
        self.bin_len = np.array(length)
        self.fail = np.zeros(len(clip))  # EMA of failures per bin
        self._new = np.zeros(len(clip))

    @property
    def num_bins(self) -> int:
        return len(self.bin_clip)

    def probabilities(self) -> np.ndarray:
        if self.mode == "uniform":
            p = self.bin_len.astype(float)
        else:
            p = self.fail + self.uniform_ratio / self.num_bins
        return p / p.sum()

    def sample(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(clip, frame) for n episodes."""
        if self.mode == "start":
            clip = rng.integers(0, self.lib.num_clips, n)
            return clip, np.zeros(n, dtype=np.int64)
        b = rng.choice(self.num_bins, size=n, p=self.probabilities())
        frame = self.bin_start[b] + (rng.random(n) * self.bin_len[b]).astype(np.int64)
        return self.bin_clip[b], frame

    def bin_of(self, clip: np.ndarray, frame: np.ndarray) -> np.ndarray:
        first = np.searchsorted(self.bin_clip, clip, side="left")
        last = np.searchsorted(self.bin_clip, clip, side="right") - 1
        return np.minimum(first + frame // self.bin_frames, last)

    def record(self, clip: np.ndarray, frame: np.ndarray) -> None:
        """Count failures of the current step (call once per env step, possibly with none)."""
        if len(clip):
            np.add.at(self._new, self.bin_of(np.asarray(clip), np.asarray(frame)), 1.0)

    def update(self) -> None:
        """Fold this step's failures into the EMA."""
        self.fail = self.ema * self._new + (1 - self.ema) * self.fail
        self._new[:] = 0

    def state_dict(self) -> dict:
        return {"fail": self.fail.copy()}

    def load_state_dict(self, d: dict) -> None:
        if len(d["fail"]) == self.num_bins:
            self.fail = np.asarray(d["fail"], dtype=float).copy()
        else:
            log.warning("sampler state has %d bins, library %d: starting fresh", len(d["fail"]), self.num_bins)

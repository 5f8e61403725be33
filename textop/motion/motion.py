"""The one motion format of textop: ``Motion`` and its .npz file (atomic writes, validated loads)."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from textop.errors import TextopError
from textop.geometry import quat_continuous
from textop.robot.g1 import NUM_DOF

FORMAT_VERSION = 1
MIN_FRAMES = 2
QUAT_NORM_TOLERANCE = 1e-3

Label = tuple[int, int, str]  # (start_frame, end_frame exclusive, text)


class MotionError(TextopError, ValueError):
    """Bad motion data; the message names the problem (and the file, where there is one)."""


@dataclass
class Motion:
    """A G1 motion: z-up metres, wxyz root quaternion, 29 joints in G1 order, foot contacts.

    ``contacts`` left as None is computed from forward kinematics with the paper's rule.
    ``labels`` are frame spans [start, end) with a text each.
    """

    fps: float
    root_pos: np.ndarray
    root_quat: np.ndarray
    dof_pos: np.ndarray
    contacts: np.ndarray | None = None
    labels: list[Label] = field(default_factory=list)
    source: str = ""

    def __post_init__(self) -> None:
        self.validate()

    @property
    def num_frames(self) -> int:
        return len(self.root_pos)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.num_frames - 1) / self.fps

    def validate(self) -> None:
        """Check shapes and values; renormalise near-unit quaternions; make them hemisphere-continuous."""
        try:
            fps = float(self.fps)
        except (TypeError, ValueError):
            raise MotionError(f"fps must be a number, got {self.fps!r}") from None
        if not np.isfinite(fps) or fps <= 0:
            raise MotionError(f"fps must be > 0, got {self.fps}")
        self.fps = fps
        for name, width in (("root_pos", 3), ("root_quat", 4), ("dof_pos", NUM_DOF)):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.ndim != 2 or arr.shape[1] != width:
                raise MotionError(f"{name} must have shape (T, {width}), got {arr.shape}")
            bad = ~np.isfinite(arr)
            if bad.any():
                frame = int(np.argwhere(bad)[0, 0])
                raise MotionError(f"{name} contains NaN/inf ({int(bad.sum())} values, first at frame {frame})")
            setattr(self, name, arr)
        n = len(self.root_pos)
        if len(self.root_quat) != n or len(self.dof_pos) != n:
            raise MotionError(
                f"frame counts differ: root_pos {n}, root_quat {len(self.root_quat)}, dof_pos {len(self.dof_pos)}"
            )
        if n < MIN_FRAMES:
            raise MotionError(f"too short: {n} frame(s), need at least {MIN_FRAMES}")
        norms = np.linalg.norm(self.root_quat, axis=1)
        worst = int(np.argmax(np.abs(norms - 1)))
        if abs(norms[worst] - 1) > QUAT_NORM_TOLERANCE:
            raise MotionError(
                f"root_quat is not unit norm (|q| = {norms[worst]:.4f} at frame {worst}); "
                "check the quaternion order/columns"
            )
        if np.abs(norms - 1).max() > 1e-12:  # leave exact data bit-identical (save/load round trips)
            self.root_quat = self.root_quat / norms[:, None]
        self.root_quat = quat_continuous(self.root_quat)
        if self.contacts is None:
            from textop.motion.contacts import compute_contacts

            self.contacts = compute_contacts(self.root_pos, self.root_quat, self.dof_pos)
        c = np.asarray(self.contacts, dtype=np.float64)
        if c.shape != (n, 2):
            raise MotionError(f"contacts must have shape ({n}, 2), got {c.shape}")
        if not np.all((c == 0) | (c == 1)):
            raise MotionError("contacts must be 0 or 1")
        self.contacts = c
        labels = []
        for item in self.labels:
            try:
                start, end, text = item
                start, end = int(start), int(end)
            except (TypeError, ValueError):
                raise MotionError(f"label must be (start_frame, end_frame, text), got {item!r}") from None
            if not isinstance(text, str) or not text.strip():
                raise MotionError(f"label text must be a non-empty string, got {text!r}")
            if not 0 <= start < end <= n:
                raise MotionError(f"label span [{start}, {end}) outside the motion's {n} frames ({text!r})")
            labels.append((start, end, text.strip()))
        self.labels = labels

    def slice(self, start: int, end: int) -> Motion:
        """Frames [start, end), labels clipped to the span and shifted."""
        labels = [(max(s, start) - start, min(e, end) - start, t) for s, e, t in self.labels if s < end and e > start]
        return replace(
            self,
            root_pos=self.root_pos[start:end],
            root_quat=self.root_quat[start:end],
            dof_pos=self.dof_pos[start:end],
            contacts=self.contacts[start:end],
            labels=labels,
        )

    def text_at(self, frame: int) -> str:
        """Text of the label covering ``frame`` (the last one listed wins), '' if none."""
        text = ""
        for s, e, t in self.labels:
            if s <= frame < e:
                text = t
        return text


def atomic_write(path: str | os.PathLike, write) -> Path:
    """Call ``write(tmp_path)`` then rename onto ``path``: readers never see a partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Keep the real suffix last: some writers (ffmpeg) choose the container by extension.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes owner-only files; outputs are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def save_motion(motion: Motion, path: str | os.PathLike) -> Path:
    """Write ``motion`` as .npz atomically (temp file + rename)."""
    path = Path(path)
    if path.suffix != ".npz":
        raise MotionError(f"motion files end in .npz, got {path}")
    arrays = {
        "format_version": np.array(FORMAT_VERSION),
        "fps": np.array(motion.fps),
        "root_pos": motion.root_pos,
        "root_quat": motion.root_quat,
        "dof_pos": motion.dof_pos,
        "contacts": motion.contacts.astype(np.uint8),
        "label_start": np.array([s for s, _, _ in motion.labels], dtype=np.int64),
        "label_end": np.array([e for _, e, _ in motion.labels], dtype=np.int64),
        "label_text": np.array([t for _, _, t in motion.labels], dtype=np.str_),
        "source": np.array(motion.source, dtype=np.str_),
    }

    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    return atomic_write(path, write)


def motion_from_arrays(data) -> Motion:
    """Build a Motion from a textop npz mapping (np.load result or dict)."""
    missing = [k for k in ("fps", "root_pos", "root_quat", "dof_pos") if k not in data]
    if missing:
        raise MotionError(f"not a textop motion file (missing {', '.join(missing)})")
    labels = []
    if "label_text" in data:
        labels = [
            (int(s), int(e), str(t))
            for s, e, t in zip(data["label_start"], data["label_end"], data["label_text"], strict=True)
        ]
    return Motion(
        fps=float(np.asarray(data["fps"]).reshape(-1)[0]),
        root_pos=data["root_pos"],
        root_quat=data["root_quat"],
        dof_pos=data["dof_pos"],
        contacts=data["contacts"] if "contacts" in data else None,
        labels=labels,
        source=str(data["source"]) if "source" in data else "",
    )


def load_motion(path: str | os.PathLike) -> Motion:
    """Read and validate a textop .npz motion; errors name the file and the problem."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            return motion_from_arrays(data)
    except MotionError as e:
        raise MotionError(f"{path}: {e}") from None
    except (OSError, ValueError) as e:
        raise MotionError(f"{path}: cannot read motion file ({e})") from None

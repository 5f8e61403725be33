"""Human motion as read from mocap files: global joint positions/orientations of a named skeleton.

Every reader converts to the project's world frame here (z-up, metres) so retargeting never
has to know where a file came from.
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from textop.errors import TextopError

# Rotation taking a y-up world (BVH, ASF/AMC, SMPL model frame) to our z-up world: y -> z, z -> -y.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# Candidate length units of mocap files, chosen by the body size they imply (metres per unit).
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}
TYPICAL_BODY_EXTENT_M = 1.6


class SkeletonError(TextopError, ValueError):
    """Unreadable or unsupported mocap input; the message names the file and the problem."""


@dataclass
class HumanMotion:
    """Global joint trajectories: positions (T, J, 3) m, orientations (T, J, 4) wxyz or None.

    ``skeleton`` names the mapping table that fits the joint names ('bandai', 'cmu', 'smpl', or '' if unknown).
    """

    fps: float
    joint_names: list[str]
    parents: list[int]
    positions: np.ndarray
    orientations: np.ndarray | None = None
    skeleton: str = ""
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=np.float64)
        t, j = self.positions.shape[:2] if self.positions.ndim == 3 else (0, 0)
        if self.positions.ndim != 3 or self.positions.shape[2] != 3:
            raise SkeletonError(f"{self.source}: positions must be (T, J, 3), got {self.positions.shape}")
        if len(self.joint_names) != j or len(self.parents) != j:
            raise SkeletonError(
                f"{self.source}: {j} joints in positions but {len(self.joint_names)} names, {len(self.parents)} parents"
            )
        if t < 2:
            raise SkeletonError(f"{self.source}: too short ({t} frame(s))")
        if not np.isfinite(self.positions).all():
            raise SkeletonError(f"{self.source}: positions contain NaN/inf")
        if self.orientations is not None and self.orientations.shape != (t, j, 4):
            raise SkeletonError(f"{self.source}: orientations must be ({t}, {j}, 4), got {self.orientations.shape}")
        if not self.fps or self.fps <= 0:
            raise SkeletonError(f"{self.source}: frame rate must be > 0, got {self.fps}")

    @property
    def num_frames(self) -> int:
        return len(self.positions)

    def index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise SkeletonError(
                f"{self.source}: joint {name!r} not in skeleton ({', '.join(self.joint_names)})"
            ) from None

    def joint(self, name: str) -> np.ndarray:
        return self.positions[:, self.index(name)]


def read_text(path: Path) -> str:
    """Text of a file, transparently gunzipping ``*.gz``."""
    path = Path(path)
    try:
        if path.suffix == ".gz":
            with gzip.open(path, "rt", encoding="utf-8", errors="replace") as f:
                return f.read()
        return path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise SkeletonError(f"{path}: cannot read ({e})") from None


def base_suffix(path: Path) -> str:
    """'.bvh' for 'x.bvh.gz', lower case."""
    suffixes = [s.lower() for s in Path(path).suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes = suffixes[:-1]
    return suffixes[-1] if suffixes else ""


def guess_unit(extent: float) -> float:
    """Metres per file unit: the candidate unit that makes the body's extent closest to a human's."""
    if extent <= 0:
        return 1.0
    return min(UNIT_SCALES.values(), key=lambda s: abs(np.log(extent * s / TYPICAL_BODY_EXTENT_M)))


def euler_matrices(angles_deg: np.ndarray, axes: str) -> np.ndarray:
    """(T, k) angles in degrees about axes like 'ZXY' -> (T, 3, 3) = R_a1 @ R_a2 @ ... (intrinsic order)."""
    angles = np.deg2rad(np.asarray(angles_deg, dtype=np.float64))
    out = np.broadcast_to(np.eye(3), (len(angles), 3, 3)).copy()
    for k, axis in enumerate(axes.upper()):
        c, s = np.cos(angles[:, k]), np.sin(angles[:, k])
        r = np.zeros((len(angles), 3, 3))
        i = "XYZ".index(axis)
        j, l = (i + 1) % 3, (i + 2) % 3
        r[:, i, i] = 1.0
        r[:, j, j] = c
        r[:, l, l] = c
        r[:, j, l] = -s
        r[:, l, j] = s
        out = out @ r
    return out

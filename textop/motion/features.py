"""The 69-d robot motion feature of TextOp (paper Algorithms 1-2) and its exact inverse.

f_t = [sin roll, cos roll - 1, sin pitch, cos pitch - 1, dyaw, contacts(2), dp_local(3), height,
       q(29), dq(29)]; roll/pitch/yaw intrinsic z-y'-x'', yaw unwrapped, deltas to the next frame,
dp expressed in the yaw-only frame of frame t. T frames give T-1 features; the inverse gives
those T-1 frames back from the features and the initial pose.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from textop.geometry import array_namespace, quat_from_euler, quat_to_euler, rotate_z, wrap_angle
from textop.robot.g1 import NUM_DOF

ROLL_PITCH = slice(0, 4)
DYAW = slice(4, 5)
CONTACTS = slice(5, 7)
DPOS = slice(7, 10)
HEIGHT = slice(10, 11)
DOF = slice(11, 11 + NUM_DOF)
DDOF = slice(11 + NUM_DOF, 11 + 2 * NUM_DOF)
FEATURE_DIM = 11 + 2 * NUM_DOF
SLICES = {
    "roll_pitch": ROLL_PITCH, "dyaw": DYAW, "contacts": CONTACTS, "dpos": DPOS,
    "height": HEIGHT, "dof": DOF, "ddof": DDOF,
}  # fmt: skip


@dataclass
class InitPose:
    """Absolute root pose at the first feature frame: position (3,) and wxyz quaternion (4,)."""

    pos: np.ndarray
    quat: np.ndarray


def encode_root(root_pos, roll, pitch, yaw):
    """The root part of a feature frame (ours and the human baseline's), numpy or torch: roll and pitch as
    (sin, cos - 1) (T-1, 4), the yaw step (T-1, 1), the step in the heading frame (T-1, 3), the height (T-1, 1).

    Yaw differences are wrapped to [-pi, pi): the same as unwrapping yaw first, so dyaw never jumps.
    """
    xp = array_namespace(root_pos)
    r, p = roll[:-1, None], pitch[:-1, None]
    roll_pitch = xp.concatenate([xp.sin(r), xp.cos(r) - 1, xp.sin(p), xp.cos(p) - 1], axis=-1)
    dyaw = wrap_angle(yaw[1:] - yaw[:-1])[..., None]
    dp = rotate_z(-yaw[:-1], root_pos[1:] - root_pos[:-1])
    return roll_pitch, dyaw, dp, root_pos[:-1, 2:3]


def decode_roll_pitch(roll_pitch):
    """(..., 4) (sin, cos - 1) pairs -> roll (...), pitch (...): the inverse of ``encode_root``'s first part."""
    xp = array_namespace(roll_pitch)
    return xp.atan2(roll_pitch[..., 0], roll_pitch[..., 1] + 1), xp.atan2(roll_pitch[..., 2], roll_pitch[..., 3] + 1)


def encode(root_pos, root_quat, dof_pos, contacts):
    """Arrays (T, .) -> features (T-1, 69), numpy or torch."""
    xp = array_namespace(root_pos)
    roll_pitch, dyaw, dp, height = encode_root(root_pos, *quat_to_euler(root_quat))
    parts = [roll_pitch, dyaw, contacts[:-1], dp, height, dof_pos[:-1], dof_pos[1:] - dof_pos[:-1]]
    return xp.concatenate(parts, axis=-1)


def integrate_root(dyaw, dp_local, init_pos, init_yaw):
    """Per-frame yaw increments (..., N) and heading-frame displacements (..., N, 3) -> yaw (..., N+1) and planar
    root position (..., N+1, 2) from the start pose: the one root integration (numpy or torch)."""
    xp = array_namespace(dyaw)
    init_yaw = init_yaw if xp is not np else np.asarray(init_yaw, dtype=float)
    zero = xp.zeros_like(dyaw[..., :1])
    yaw = init_yaw[..., None] + xp.cumsum(xp.concatenate([zero, dyaw], axis=-1), axis=-1)
    dp_world = rotate_z(yaw[..., :-1], dp_local)
    zero3 = xp.zeros_like(dp_world[..., :1, :])
    xy = init_pos[..., None, :2] + xp.cumsum(xp.concatenate([zero3, dp_world], axis=-2), axis=-2)[..., :2]
    return yaw, xy


def decode(features, init_pos, init_yaw):
    """features (..., T, 69), init_pos (..., 3), init_yaw (...) -> root_pos, root_quat, dof_pos, contacts.

    Vectorised Algorithm 2 (cumulative sums instead of the loop); works on numpy and torch.
    """
    xp = array_namespace(features)
    f = features
    roll, pitch = decode_roll_pitch(f[..., :4])
    yaw, xy = integrate_root(f[..., :-1, 4], f[..., :-1, DPOS], init_pos, init_yaw)
    root_pos = xp.concatenate([xy, f[..., HEIGHT]], axis=-1)
    root_quat = quat_from_euler(roll, pitch, yaw)
    return root_pos, root_quat, f[..., DOF], f[..., CONTACTS]


def mirror_features(features):
    """Features of the mirror image (y -> -y, as ``textop.motion.mirror.mirror_motion``), frame by frame:
    roll and yaw change sign (so do their sines and dyaw), pitch does not, contacts and joints swap sides,
    the lateral step changes sign."""
    from textop.robot.g1 import mirror_joints

    f = features.copy()
    f[..., 0] = -features[..., 0]
    f[..., DYAW] = -features[..., DYAW]
    f[..., CONTACTS] = features[..., CONTACTS][..., ::-1]
    f[..., DPOS.start + 1] = -features[..., DPOS.start + 1]
    f[..., DOF] = mirror_joints(features[..., DOF])
    f[..., DDOF] = mirror_joints(features[..., DDOF])
    return f


def motion_to_features(motion) -> tuple[np.ndarray, InitPose]:
    """Motion (T frames) -> features (T-1, 69) and the initial pose (Algorithm 1)."""
    feats = encode(motion.root_pos, motion.root_quat, motion.dof_pos, motion.contacts)
    return feats, InitPose(motion.root_pos[0].copy(), motion.root_quat[0].copy())


def features_to_motion(features, init_pose: InitPose, fps: float = 50.0, labels=(), source: str = ""):
    """Features (T, 69) + initial pose -> Motion of T frames (Algorithm 2); contacts rounded to {0, 1}."""
    from textop.motion.motion import Motion

    features = np.asarray(features, dtype=np.float64)
    if features.ndim != 2 or features.shape[1] != FEATURE_DIM:
        raise ValueError(f"features must have shape (T, {FEATURE_DIM}), got {features.shape}")
    init_yaw = np.asarray(quat_to_euler(np.asarray(init_pose.quat, dtype=np.float64))[2])
    pos, quat, dof, contacts = decode(features, np.asarray(init_pose.pos, dtype=np.float64), init_yaw)
    return Motion(
        fps=fps,
        root_pos=pos,
        root_quat=quat,
        dof_pos=dof,
        contacts=(np.asarray(contacts) > 0.5).astype(np.float64),
        labels=list(labels),
        source=source,
    )


@dataclass
class FeatureStats:
    """Per-dimension mean/std for normalisation; std floored so constant dims do not blow up."""

    mean: np.ndarray
    std: np.ndarray

    STD_FLOOR = 1e-2

    @classmethod
    def compute(cls, features: np.ndarray, std_floor: float | None = None) -> FeatureStats:
        x = np.asarray(features, dtype=np.float64)
        x = x.reshape(-1, x.shape[-1])  # any representation's width (69 for ours)
        floor = cls.STD_FLOOR if std_floor is None else std_floor
        return cls(x.mean(axis=0), np.maximum(x.std(axis=0), floor))

    def normalize(self, x):
        return (x - self._as(x, self.mean)) / self._as(x, self.std)

    def denormalize(self, x):
        return x * self._as(x, self.std) + self._as(x, self.mean)

    @staticmethod
    def _as(x, a):
        xp = array_namespace(x)
        return a if xp is np else xp.as_tensor(a, dtype=x.dtype, device=x.device)

    def save(self, path: str | os.PathLike) -> None:
        from textop.motion.motion import atomic_write

        def write(tmp):
            with open(tmp, "wb") as f:
                np.savez(f, mean=self.mean, std=self.std)

        atomic_write(path, write)

    @classmethod
    def load(cls, path: str | os.PathLike) -> FeatureStats:
        with np.load(path) as d:
            return cls(d["mean"], d["std"])

"""From human joints to G1 IK targets: resampling, yaw alignment, scaling, body frames, foot contacts.

Limb targets are re-anchored on the G1's own hips and shoulders (placed from the pelvis/torso
frames) and scaled per chain, so the robot's wider hips and longer torso do not distort its legs
and arms. Orientations are built from joint positions (pelvis from the hips and spine, torso from
the shoulders and neck, feet from ankle -> toe), which works for any skeleton whose rest pose and
joint-frame conventions we do not know.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.ndimage import gaussian_filter1d

from textop.geometry import matrix_to_quat
from textop.motion.resample import lerp_frames
from textop.retarget.skeleton import HumanMotion, SkeletonError
from textop.retarget.tables import g1_targets, skeleton_table

TARGET_FPS = 50.0
SIDES = ("left", "right")


@dataclass
class TargetConfig:
    """Knobs of target construction (defaults used for the corpus)."""

    fps: float = TARGET_FPS
    smooth_sigma: float = 1.0  # Gaussian smoothing of human joints, frames at 50 Hz (mocap jitter)
    contact_height: float = 0.05  # ankle above its standing height, m (after scaling)
    contact_speed: float = 0.30  # horizontal ankle speed, m/s
    min_contact_frames: int = 3
    lock_blend_frames: int = 4  # ramp between a locked foot and the free target
    lock_feet: bool = True


@dataclass
class Targets:
    """Per-frame IK targets at ``fps`` (world z-up, m), with what built them (for reports)."""

    fps: float
    frames: dict[str, np.ndarray]  # name -> (T, 3, 3) rotation targets
    points: dict[str, np.ndarray]  # name -> (T, 3) position targets
    contacts: np.ndarray  # (T, 2) human foot contacts used for locking
    scale: float
    arm_scale: float
    human_points: dict[str, np.ndarray] = field(default_factory=dict)  # scaled human joints (for drawing)
    height_shift: np.ndarray | None = None  # (T,) set by the solver's ground correction

    @property
    def num_frames(self) -> int:
        return len(self.contacts)


@lru_cache(maxsize=1)
def g1_rest() -> dict[str, np.ndarray]:
    """G1 body positions at the zero pose with the pelvis at the origin (all body frames are world-aligned)."""
    from textop.robot.g1 import BODY_NAMES
    from textop.robot.kinematics import fk_mujoco

    pos, _ = fk_mujoco(np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]]), np.zeros((1, 29)))
    return {n: pos[0, i] for i, n in enumerate(BODY_NAMES)}


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def frame_from_axes(y: np.ndarray, z_hint: np.ndarray) -> np.ndarray:
    """Right-handed rotation (T, 3, 3) with columns x forward, y (exact), z up-ish from ``z_hint``."""
    y = _normalize(y)
    x = _normalize(np.cross(y, z_hint))
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def _spans(mask: np.ndarray) -> list[tuple[int, int]]:
    padded = np.concatenate([[0], mask.astype(np.int8), [0]])
    d = np.diff(padded)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def detect_foot_contacts(ankle: np.ndarray, standing_height: float, fps: float, cfg: TargetConfig) -> np.ndarray:
    """(T, 3) ankle -> (T,) bool: low and slow for at least ``min_contact_frames``."""
    speed = np.linalg.norm(np.gradient(ankle[:, :2], axis=0), axis=1) * fps
    mask = (ankle[:, 2] < standing_height + cfg.contact_height) & (speed < cfg.contact_speed)
    for s, e in _spans(mask):
        if e - s < cfg.min_contact_frames:
            mask[s:e] = False
    return mask


def _lock(target: np.ndarray, mask: np.ndarray, height: float, blend: int) -> np.ndarray:
    """Hold the foot still (mean xy of the span, standing height) while in contact.

    Around a span the correction made at its boundary fades out linearly over ``blend`` frames while
    following the free target (so a fast lift-off is not dragged back toward the planted spot).
    """
    out = target.copy()
    offset = np.zeros_like(target)
    weight = np.zeros(len(target))
    for s, e in _spans(mask):
        lock = np.array([*target[s:e, :2].mean(axis=0), height])
        out[s:e] = lock
        weight[s:e] = 1.0
        for k in range(1, blend + 1):
            w = 1.0 - k / (blend + 1)
            for t, ref in ((s - k, s), (e - 1 + k, e - 1)):
                if 0 <= t < len(target) and not mask[t] and weight[t] < w:
                    weight[t] = w
                    offset[t] = lock - target[ref]
    ramp = (weight > 0) & (weight < 1)
    out[ramp] = target[ramp] + weight[ramp, None] * offset[ramp]
    out[:, 2] = np.where(ramp, np.maximum(out[:, 2], height), out[:, 2])
    return out


def build_targets(human: HumanMotion, skeleton: str | None = None, cfg: TargetConfig | None = None) -> Targets:
    """Targets for the G1 bodies named in ``g1_targets.json`` from a human clip."""
    cfg = cfg or TargetConfig()
    name = skeleton or human.skeleton
    if not name:
        raise SkeletonError(
            f"{human.source}: unknown skeleton (joints: {', '.join(human.joint_names[:8])}...); pass --skeleton"
        )
    roles = skeleton_table(name)["roles"]
    raw = np.stack([human.joint(roles[r]) for r in roles], axis=1)  # (T, R, 3)
    raw = lerp_frames(raw, human.fps, cfg.fps)
    if cfg.smooth_sigma > 0:
        raw = gaussian_filter1d(raw, cfg.smooth_sigma, axis=0, mode="nearest")
    p = {r: raw[:, k] for k, r in enumerate(roles)}
    t = len(raw)
    up = np.array([0.0, 0.0, 1.0])

    # Initial yaw alignment: face +x, hip centre over the origin, at the start of the clip.
    hip_c = 0.5 * (p["hip_left"] + p["hip_right"])
    n0 = max(1, min(t, int(0.5 * cfg.fps)))
    fwd = np.cross(p["hip_left"][:n0] - p["hip_right"][:n0], up).mean(axis=0)
    yaw = np.arctan2(fwd[1], fwd[0])
    c, s = np.cos(-yaw), np.sin(-yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    origin = np.array([hip_c[0, 0], hip_c[0, 1], 0.0])
    for r in p:
        p[r] = (p[r] - origin) @ rz.T

    # Scale: legs set the body scale, arms their own; ground from the lowest foot joints.
    def chain_length(names):
        segs = zip(names, names[1:], strict=False)
        return float(np.median(sum(np.linalg.norm(p[a] - p[b], axis=1) for a, b in segs)))

    rest = g1_rest()
    anchors = g1_targets()["g1_anchors"]

    def g1_chain(names):
        return sum(np.linalg.norm(rest[anchors[a]] - rest[anchors[b]]) for a, b in zip(names, names[1:], strict=False))

    legs = [("hip_%s", "knee_%s", "ankle_%s")]
    arms = [("shoulder_%s", "elbow_%s", "wrist_%s")]
    human_leg = np.mean([chain_length([x % side for x in legs[0]]) for side in SIDES])
    human_arm = np.mean([chain_length([x % side for x in arms[0]]) for side in SIDES])
    if human_leg < 1e-3 or human_arm < 1e-3:
        raise SkeletonError(f"{human.source}: degenerate skeleton (leg {human_leg:.3f} m, arm {human_arm:.3f} m)")
    scale = float(np.mean([g1_chain([x % side for x in legs[0]]) for side in SIDES]) / human_leg)
    arm_scale = float(np.mean([g1_chain([x % side for x in arms[0]]) for side in SIDES]) / human_arm)
    feet_low = np.minimum.reduce([p[f"{k}_{side}"][:, 2] for k in ("ankle", "toe") for side in SIDES])
    ground = float(np.percentile(feet_low, 2))
    for r in p:
        p[r] = (p[r] - np.array([0.0, 0.0, ground])) * scale

    # Standing ankle height: the human's (in contact, after scaling) is moved onto the G1's.
    g1_ankle_h = _sole_offset()
    ankle_z = np.concatenate([p["ankle_left"][:, 2], p["ankle_right"][:, 2]])
    human_ankle_h = float(np.percentile(ankle_z, 10))
    for r in p:
        p[r] = p[r] - np.array([0.0, 0.0, human_ankle_h - g1_ankle_h])

    # Body frames from joint positions.
    hip_c = 0.5 * (p["hip_left"] + p["hip_right"])
    sh_c = 0.5 * (p["shoulder_left"] + p["shoulder_right"])
    r_pelvis = frame_from_axes(p["hip_left"] - p["hip_right"], p["spine"] - hip_c)
    r_torso = frame_from_axes(p["shoulder_left"] - p["shoulder_right"], p["neck"] - 0.5 * (p["spine"] + hip_c))
    del sh_c

    contacts = np.zeros((t, 2), dtype=bool)
    feet_r = {}
    for k, side in enumerate(SIDES):
        contacts[:, k] = detect_foot_contacts(p[f"ankle_{side}"], g1_ankle_h, cfg.fps, cfg)
        d = _normalize(p[f"toe_{side}"] - p[f"ankle_{side}"])
        pitch = np.arcsin(np.clip(-d[:, 2], -1, 1))  # > 0: toe below ankle
        flat = np.median(pitch[contacts[:, k]]) if contacts[:, k].sum() > 5 else np.median(pitch)
        heading = _normalize(np.stack([d[:, 0], d[:, 1], np.zeros(t)], axis=1))
        y = np.cross(up, heading)
        rel = pitch - flat  # pitch of the sole relative to a flat foot
        x = heading * np.cos(rel)[:, None] - up * np.sin(rel)[:, None]
        feet_r[side] = np.stack([x, y, np.cross(x, y)], axis=-1)

    # G1-anchored limb targets.
    pelvis_off = rest["pelvis"] - 0.5 * (rest[anchors["hip_left"]] + rest[anchors["hip_right"]])
    pelvis_pos = hip_c + np.einsum("tij,j->ti", r_pelvis, pelvis_off)
    torso_off = rest["torso_link"] - rest["pelvis"]
    torso_pos = pelvis_pos + np.einsum("tij,j->ti", r_pelvis, torso_off)
    points = {"pelvis": pelvis_pos}
    for side in SIDES:
        hip_t = pelvis_pos + np.einsum("tij,j->ti", r_pelvis, rest[anchors[f"hip_{side}"]] - rest["pelvis"])
        for j in ("knee", "ankle"):
            points[f"{j}_{side}"] = hip_t + (p[f"{j}_{side}"] - p[f"hip_{side}"])
        sh_t = torso_pos + np.einsum("tij,j->ti", r_torso, rest[anchors[f"shoulder_{side}"]] - rest["torso_link"])
        for j in ("elbow", "wrist"):
            points[f"{j}_{side}"] = sh_t + arm_scale / scale * (p[f"{j}_{side}"] - p[f"shoulder_{side}"])
        if cfg.lock_feet:
            points[f"ankle_{side}"] = _lock(
                points[f"ankle_{side}"], contacts[:, SIDES.index(side)], g1_ankle_h, cfg.lock_blend_frames
            )
    frames = {"pelvis": r_pelvis, "torso": r_torso, "foot_left": feet_r["left"], "foot_right": feet_r["right"]}
    return Targets(
        fps=cfg.fps,
        frames=frames,
        points=points,
        contacts=contacts,
        scale=scale,
        arm_scale=arm_scale,
        human_points=p,
    )


@lru_cache(maxsize=1)
def _sole_offset() -> float:
    """Height of the ankle_roll_link origin above the lowest sole point with the foot flat, m."""
    from textop.retarget.quality import sole_points_local

    points, radius = sole_points_local()
    return float(radius - points[:, 2].min())


def quat_targets(r: np.ndarray) -> np.ndarray:
    return matrix_to_quat(r)

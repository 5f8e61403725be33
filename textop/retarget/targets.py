"""From human joints to G1 IK targets: resampling, yaw alignment, scaling, body frames, foot contacts.

Limb targets are re-anchored on the G1's own hips and shoulders (placed from the pelvis/torso
frames) and scaled per chain, so the robot's wider hips and longer torso do not distort its legs
and arms. Orientations are built from joint positions (pelvis from the hips and spine, torso from
the shoulders and neck, feet from ankle -> toe), which works for any skeleton whose rest pose and
joint-frame conventions we do not know.

Swing feet (see ``swing_feet``): the G1 foot is one rigid plate with no toe joint, so the human's toe-off
pitch copied onto it buries the G1 toe and the retargeted robot shuffles. In swing the G1 sole's heel and toe
are kept at or above the human's own foot clearance (the rise of their heel and toe over the standing pose,
scaled with the leg), first by flattening the pitch toward the human's, then by lifting the ankle; the foot's
heading in the air turns smoothly from one footprint's to the next (the human toe vector's horizontal part is
unreliable once the foot points down).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d, minimum_filter1d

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
    swing_clearance: float = 1.0  # share of the human's foot clearance the G1 sole keeps in swing (0: off)
    min_swing_clearance: float = 0.03  # m at mid-swing (the step arc, see step_arc), even where the human shuffles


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
    r_pelvis = frame_from_axes(p["hip_left"] - p["hip_right"], p["spine"] - hip_c)
    r_torso = frame_from_axes(p["shoulder_left"] - p["shoulder_right"], p["neck"] - 0.5 * (p["spine"] + hip_c))

    contacts = np.zeros((t, 2), dtype=bool)
    pitch_rel, yaw, clearance = {}, {}, {}
    for k, side in enumerate(SIDES):
        contacts[:, k] = detect_foot_contacts(p[f"ankle_{side}"], g1_ankle_h, cfg.fps, cfg)
        d = _normalize(p[f"toe_{side}"] - p[f"ankle_{side}"])
        pitch = np.arcsin(np.clip(-d[:, 2], -1, 1))  # > 0: toe below ankle
        flat = np.median(pitch[contacts[:, k]]) if contacts[:, k].sum() > 5 else np.median(pitch)
        pitch_rel[side] = pitch - flat  # pitch of the sole relative to a flat foot
        yaw[side] = _swing_yaw(np.arctan2(d[:, 1], d[:, 0]), contacts[:, k])
        rise = [p[f"{j}_{side}"][:, 2] - np.percentile(p[f"{j}_{side}"][:, 2], 10) for j in ("ankle", "toe")]
        human = cfg.swing_clearance * np.maximum(0.0, np.minimum(*rise))
        clearance[side] = np.where(
            contacts[:, k], 0.0, np.maximum(human, step_arc(contacts[:, k], cfg.min_swing_clearance))
        )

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
    feet_r = {}
    for side in SIDES:
        feet_r[side], points[f"ankle_{side}"] = swing_feet(
            points[f"ankle_{side}"], pitch_rel[side], yaw[side], clearance[side]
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


def step_arc(contact: np.ndarray, height: float) -> np.ndarray:
    """(T,) arc of ``height`` over each swing between two footprints, sqrt(sin) so the foot clears the floor
    early and late in the step (0 while planted, and before the first / after the last footprint)."""
    out = np.zeros(len(contact))
    for s, e in _spans(~contact):
        if s > 0 and e < len(contact):
            out[s:e] = height * np.sqrt(np.sin(np.pi * (np.arange(s, e) - s + 0.5) / (e - s)))
    return out


def _swing_yaw(raw: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """(T,) foot heading: the human's while planted, in the air turned linearly from the last footprint's
    to the next one's (held at the clip's ends); the raw heading where the foot never touches down."""
    if contact.sum() < 2:
        return np.unwrap(raw)
    anchors = np.flatnonzero(contact)
    unwrapped = np.unwrap(raw[anchors])
    return np.interp(np.arange(len(raw)), anchors, unwrapped)


def foot_rotation(pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(T, 3, 3) sole frames: heading ``yaw``, toe down by ``pitch`` (rad), no roll."""
    up = np.array([0.0, 0.0, 1.0])
    heading = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    x = heading * np.cos(pitch)[:, None] - up * np.sin(pitch)[:, None]
    y = np.cross(up, heading)
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def g1_sole_height(ankle: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """(T,) lowest point of the G1 sole with the ankle_roll_link at ``ankle`` (T, 3) turned by ``rot`` (T, 3, 3)."""
    from textop.motion.contacts import sole_points_local

    pts, radius = sole_points_local()
    return ankle[:, 2] + (rot[:, 2, :] @ pts.T).min(axis=1) - radius


def swing_feet(ankle: np.ndarray, pitch: np.ndarray, yaw: np.ndarray, clearance: np.ndarray, steps: int = 20):
    """Sole rotations (T, 3, 3) and ankle targets (T, 3) whose lowest sole point stays >= ``clearance`` (T,).

    The human's pitch is scaled toward flat just as much as needed (the largest share of it that clears), then
    whatever is still missing at a flat foot lifts the ankle; both are smoothed over a few frames.
    """
    shares = np.linspace(1.0, 0.0, steps + 1)
    low = np.stack([g1_sole_height(ankle, foot_rotation(a * pitch, yaw)) for a in shares])  # (S, T)
    ok = low >= clearance - 1e-4
    share = np.where(ok.any(axis=0), shares[np.argmax(ok, axis=0)], 0.0)
    share = gaussian_filter1d(minimum_filter1d(share, 5), 1.0, mode="nearest")
    rot = foot_rotation(share * pitch, yaw)
    lift = np.maximum(0.0, clearance - g1_sole_height(ankle, rot))
    lift = gaussian_filter1d(maximum_filter1d(lift, 5), 1.0, mode="nearest")
    return rot, ankle + lift[:, None] * np.array([0.0, 0.0, 1.0])


@lru_cache(maxsize=1)
def _sole_offset() -> float:
    """Height of the ankle_roll_link origin above the lowest sole point with the foot flat, m."""
    return float(-g1_sole_height(np.zeros((1, 3)), np.eye(3)[None])[0])


def quat_targets(r: np.ndarray) -> np.ndarray:
    return matrix_to_quat(r)

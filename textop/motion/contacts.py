"""Foot contacts. Two rules, for two uses:

- the paper's (after PBHC), the feature's contact channel: the ankle moves less than sqrt(0.002) m to the next
  frame (slower than 2.2 m/s at 50 Hz) and is below 0.2 m. It marks nearly every frame of a walk, swing included;
- true contact, what a person is shown (``motion info``): the ankle slower than 0.3 m/s horizontally and within
  8 cm of the floor. On LAFAN1 walks the G1's stance ankles sit at 0.045-0.055 m and move < 0.1 m/s, its
  swing ankles at ~0.1 m and 1-2 m/s (``true_contacts`` separates them; tested on a real clip).

And the foot plausibility figures every report shows (retargeting, corpus, generator, ``eval report``), all from
the lowest point of the foot's collision capsules (the "sole"), see ``foot_metrics``."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

from textop.geometry import quat_rotate
from textop.robot.g1 import FEET_BODIES, body_index

VEL_THRESHOLD = 0.002  # squared displacement per frame, m^2
HEIGHT_THRESHOLD = 0.2  # ankle height, m


def contacts_from_ankles(
    ankle_pos: np.ndarray, vel_threshold: float = VEL_THRESHOLD, height_threshold: float = HEIGHT_THRESHOLD
) -> np.ndarray:
    """ankle_pos (T, 2, 3) left/right -> contacts (T, 2) in {0, 1}; the last frame repeats the one before."""
    disp2 = np.sum(np.diff(ankle_pos, axis=0) ** 2, axis=-1)  # (T-1, 2)
    disp2 = np.concatenate([disp2, disp2[-1:]], axis=0)
    return ((disp2 < vel_threshold) & (ankle_pos[..., 2] < height_threshold)).astype(np.float64)


def compute_contacts(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray) -> np.ndarray:
    from textop.robot.kinematics import fk_mujoco

    pos, _ = fk_mujoco(root_pos, root_quat, dof_pos)
    return contacts_from_ankles(pos[:, body_index(FEET_BODIES)])


TRUE_SPEED = 0.3  # m/s, horizontal ankle speed
TRUE_HEIGHT = 0.08  # m, ankle (roll link) height


def true_contacts(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray, fps: float = 50.0) -> np.ndarray:
    """(T, 2) bool left/right: the foot stands on the floor (slow and low), not merely 'slower than 2.2 m/s'."""
    from textop.robot.kinematics import fk_mujoco

    pos, _ = fk_mujoco(root_pos, root_quat, dof_pos)
    ankle = pos[:, body_index(FEET_BODIES)]
    speed = np.linalg.norm(np.gradient(ankle[..., :2], 1.0 / fps, axis=0), axis=-1)
    return (speed < TRUE_SPEED) & (ankle[..., 2] < TRUE_HEIGHT)


@lru_cache(maxsize=1)
def sole_points_local() -> tuple[np.ndarray, float]:
    """Endpoints (K, 3) of the left foot's collision capsules in the ankle_roll_link frame, and their radius.

    The right foot is the mirror image (same x, z), so the lowest-point computation uses these for both.
    """
    import mujoco

    from textop.robot.g1 import load_model

    model = load_model()
    body = model.body(FEET_BODIES[0]).id
    pts, radii = [], []
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != body or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_CAPSULE:
            continue
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, model.geom_quat[g])
        axis = mat.reshape(3, 3)[:, 2]
        half = model.geom_size[g][1]
        pts += [model.geom_pos[g] + half * axis, model.geom_pos[g] - half * axis]
        radii.append(model.geom_size[g][0])
    if not pts:
        raise RuntimeError(f"no capsule collision geoms on {FEET_BODIES[0]} in the G1 model")
    return np.array(pts), float(max(radii))


def sole_heights(foot_pos: np.ndarray, foot_quat: np.ndarray) -> np.ndarray:
    """(..., 2, 3), (..., 2, 4) feet poses -> (..., 2) lowest sole point z."""
    pts, radius = sole_points_local()
    world = foot_pos[..., None, :] + quat_rotate(
        foot_quat[..., None, :], np.broadcast_to(pts, (*foot_pos.shape[:-1], *pts.shape))
    )
    return world[..., 2].min(axis=-1) - radius


SWING_SPEED = 0.5  # m/s, horizontal ankle speed above which a foot counts as moving (swing)
PLANTED_SOLE_HEIGHT = 0.02  # m, a sole this low is on the floor (skating, floating)


@dataclass
class FootMetrics:
    """Foot plausibility of one motion (lengths in cm, speeds in cm/s, shares in %).

    - swing clearance: lowest sole point over frames where that foot moves faster than ``SWING_SPEED``
      (median and 10th percentile; a foot sliding along the floor scores ~0, a lifted swing 1.5-3 cm);
    - skating: mean horizontal speed of a sole within ``PLANTED_SOLE_HEIGHT`` of the floor (on two frames);
    - penetration: how far the lowest sole goes below the floor (max);
    - floating: share of frames with both soles above ``PLANTED_SOLE_HEIGHT`` (a run's flight, or a hover).
    """

    swing_clearance_cm: float
    swing_clearance_p10_cm: float
    swing_share_pct: float
    skating_cm_s: float
    penetration_cm: float
    floating_pct: float

    def as_dict(self) -> dict:
        return {k: round(v, 3) for k, v in asdict(self).items()}


def foot_metrics_from_feet(foot_pos: np.ndarray, foot_quat: np.ndarray, fps: float) -> FootMetrics:
    """Foot figures from (T, 2, 3) ankle_roll_link positions and (T, 2, 4) wxyz orientations."""
    if len(foot_pos) < 2:
        raise ValueError(f"foot metrics need at least 2 frames, got {len(foot_pos)}")
    sole = sole_heights(foot_pos, foot_quat)  # (T, 2)
    speed = np.linalg.norm(np.gradient(foot_pos[..., :2], 1.0 / fps, axis=0), axis=-1)  # (T, 2)
    swing = speed > SWING_SPEED
    clearance = sole[swing]
    low = sole < PLANTED_SOLE_HEIGHT
    both = low[:-1] & low[1:]
    step = np.linalg.norm(np.diff(foot_pos[..., :2], axis=0), axis=-1) * fps
    return FootMetrics(
        swing_clearance_cm=float(np.median(clearance) * 100) if clearance.size else float("nan"),
        swing_clearance_p10_cm=float(np.percentile(clearance, 10) * 100) if clearance.size else float("nan"),
        swing_share_pct=float(swing.mean() * 100),
        skating_cm_s=float(step[both].mean() * 100) if both.any() else 0.0,
        penetration_cm=float(max(0.0, -sole.min()) * 100),
        floating_pct=float((~low).all(axis=1).mean() * 100),
    )


def foot_metrics(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray, fps: float = 50.0) -> FootMetrics:
    """Foot figures of a G1 motion (root (T, 3), wxyz (T, 4), joints (T, 29)) by forward kinematics."""
    from textop.robot.kinematics import fk_mujoco

    pos, quat = fk_mujoco(root_pos, root_quat, dof_pos)
    feet = body_index(FEET_BODIES)
    return foot_metrics_from_feet(pos[:, feet], quat[:, feet], fps)


def summarize_foot_metrics(rows: list[FootMetrics]) -> dict[str, float]:
    """Median over motions of each figure (NaN clearances, i.e. motions without swing, left out)."""
    out = {}
    for key in asdict(rows[0]) if rows else ():
        vals = np.array([getattr(r, key) for r in rows], dtype=float)
        vals = vals[np.isfinite(vals)]
        out[key] = float(np.median(vals)) if vals.size else float("nan")
    return out

"""Retargeting quality: foot skating, ground penetration, joint-limit violations, end-effector error.

Definitions (stated here because the acceptance thresholds refer to them):
- sole height: lowest point of the foot's collision capsules (exact for capsules: min endpoint z - radius).
- foot skating (cm/s): mean horizontal speed of the ankle_roll_link over frames where the foot should be
  planted (``planted``: the human's ankle is low and slow, see targets.detect_foot_contacts; default the
  Motion's contact flags) AND the robot's sole is within 2 cm of the ground.
- skating_paper_rule (cm/s): the same over the Motion's own contact flags (the paper's loose rule, which
  also flags the low part of swing phases at up to 2.2 m/s, so it is reported but not the criterion).
- penetration (cm): max over frames and feet of how far the sole is below z = 0.
- joint-limit violations: count of (frame, joint) values outside the MJCF ranges by more than 1e-6 rad.
- end-effector error (cm): mean distance of ankles and wrists to their IK targets (scaled human).
- swing clearance (cm): median and 10th percentile of the sole height while the foot moves (see
  ``textop.motion.contacts.FootMetrics``, the same figure every report shows).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from textop.motion.contacts import PLANTED_SOLE_HEIGHT, foot_metrics_from_feet, sole_heights
from textop.robot.g1 import FEET_BODIES, body_index, joint_limits

LIMIT_TOLERANCE = 1e-6  # rad


@dataclass
class Quality:
    frames: int
    foot_skating_cm_s: float
    penetration_cm: float
    floating_cm: float  # median sole height of contact frames
    skating_paper_rule_cm_s: float
    limit_violations: int
    ee_error_cm: float
    max_ee_error_cm: float
    swing_clearance_cm: float = float("nan")
    swing_clearance_p10_cm: float = float("nan")
    swing_share_pct: float = 0.0

    def as_dict(self) -> dict:
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def _skating(pos_xy: np.ndarray, mask: np.ndarray, fps: float) -> float:
    vel = np.linalg.norm(np.diff(pos_xy, axis=0), axis=-1) * fps  # (T-1, 2)
    both = mask[:-1] & mask[1:]
    return float(vel[both].mean() * 100) if both.any() else 0.0


def evaluate(motion, ee_targets: dict[str, np.ndarray] | None = None, planted: np.ndarray | None = None) -> Quality:
    """Quality figures of a G1 ``Motion``; ``ee_targets`` maps G1 body -> (T, 3) target positions."""
    from textop.robot.kinematics import fk_mujoco

    pos, quat = fk_mujoco(motion.root_pos, motion.root_quat, motion.dof_pos)
    feet = body_index(FEET_BODIES)
    sole = sole_heights(pos[:, feet], quat[:, feet])
    paper = motion.contacts.astype(bool)
    planted = paper if planted is None else np.asarray(planted, dtype=bool)
    skating = _skating(pos[:, feet, :2], planted & (sole < PLANTED_SOLE_HEIGHT), motion.fps)
    skating_paper = _skating(pos[:, feet, :2], paper & (sole < PLANTED_SOLE_HEIGHT), motion.fps)
    lim = joint_limits()
    viol = int(((motion.dof_pos < lim[:, 0] - LIMIT_TOLERANCE) | (motion.dof_pos > lim[:, 1] + LIMIT_TOLERANCE)).sum())
    floating = float(np.median(sole[motion.contacts.astype(bool)]) * 100) if motion.contacts.any() else 0.0
    errs = []
    for name, target in (ee_targets or {}).items():
        errs.append(np.linalg.norm(pos[:, body_index([name])[0]] - target, axis=1))
    err = np.stack(errs) if errs else np.zeros((1, 1))
    feet_figures = foot_metrics_from_feet(pos[:, feet], quat[:, feet], motion.fps) if motion.num_frames > 1 else None
    return Quality(
        frames=motion.num_frames,
        foot_skating_cm_s=skating,
        skating_paper_rule_cm_s=skating_paper,
        penetration_cm=float(max(0.0, -sole.min()) * 100),
        floating_cm=floating,
        limit_violations=viol,
        ee_error_cm=float(err.mean() * 100),
        max_ee_error_cm=float(err.max() * 100),
        swing_clearance_cm=feet_figures.swing_clearance_cm if feet_figures else float("nan"),
        swing_clearance_p10_cm=feet_figures.swing_clearance_p10_cm if feet_figures else float("nan"),
        swing_share_pct=feet_figures.swing_share_pct if feet_figures else 0.0,
    )

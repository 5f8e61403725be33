"""Frame-by-frame differential IK on the G1 MuJoCo model with mink (QP solver: daqp).

Each frame starts from the previous solution (temporal coherence) and takes a few Gauss-Newton
steps; the QP keeps every joint inside its MJCF range, Levenberg-Marquardt damping penalises large
steps, and a weak posture task resolves redundancy (wrists, waist) toward the standing pose.
Afterwards: light temporal smoothing, clipping to the limits, and per-frame height correction so
the lowest sole point touches the ground during contact and never goes below it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from textop.geometry import matrix_to_quat, quat_continuous
from textop.motion.motion import Motion
from textop.retarget.tables import g1_targets
from textop.retarget.targets import Targets
from textop.robot.g1 import DEFAULT_DOF_POS, FEET_BODIES, body_index, joint_limits


@dataclass
class IKConfig:
    solver: str = "daqp"
    iterations: int = 2  # per frame, warm-started from the previous frame
    first_iterations: int = 40  # from the standing pose to the first frame
    damping: float = 1e-2  # damping on the joint step (temporal smoothness)
    swing_foot_orientation: float = 0.1  # foot orientation cost factor while the human foot is in the air
    task_lm_damping: float = 1.0  # per-task Levenberg-Marquardt damping (robust to unreachable targets)
    posture_cost: float = 0.05
    smooth_sigma: float = 0.4  # Gaussian smoothing of joints and root, frames (more smears planted feet)
    limit_margin: float = 1e-4  # rad inside the hard limits after smoothing
    ground_blend_frames: int = 6  # height correction is interpolated over flight phases


class Retargeter:
    """Holds the mink configuration and tasks; ``solve(targets)`` -> Motion at the targets' rate."""

    def __init__(self, config: IKConfig | None = None):
        import mink

        from textop.robot.g1 import load_model

        self.config = cfg = config or IKConfig()
        self.model = load_model()
        self.mink = mink
        self.configuration = mink.Configuration(self.model)
        table = g1_targets()
        self.frame_tasks = {
            name: mink.FrameTask(spec["body"], "body", position_cost=spec["position_cost"],
                                 orientation_cost=spec["orientation_cost"], lm_damping=cfg.task_lm_damping)
            for name, spec in table["frames"].items()
        }  # fmt: skip
        lm = cfg.task_lm_damping
        self.point_tasks = {
            name: mink.FrameTask(spec["body"], "body", position_cost=spec["cost"], orientation_cost=0.0, lm_damping=lm)
            for name, spec in table["points"].items()
        }
        self.foot_orientation_cost = {k: table["frames"][k]["orientation_cost"] for k in ("foot_left", "foot_right")}
        self.posture = mink.PostureTask(self.model, cost=cfg.posture_cost)
        q0 = self._standing_q()
        self.posture.set_target(q0)
        self.tasks = [*self.frame_tasks.values(), *self.point_tasks.values(), self.posture]
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.point_bodies = {name: spec["body"] for name, spec in table["points"].items()}
        self.frame_bodies = {name: spec["body"] for name, spec in table["frames"].items()}

    def _standing_q(self) -> np.ndarray:
        q = np.zeros(self.model.nq)
        q[2], q[3] = 0.76, 1.0
        q[7:] = DEFAULT_DOF_POS
        return q

    def _set_targets(self, targets: Targets, t: int) -> None:
        se3 = self.mink.SE3
        # Feet follow the human foot's orientation firmly only while planted: in the air a steep toe-off
        # pitch beyond the G1 ankle range would otherwise pull the whole body down.
        for k, name in enumerate(("foot_left", "foot_right")):
            scale = 1.0 if targets.contacts[t, k] else self.config.swing_foot_orientation
            self.frame_tasks[name].set_orientation_cost(self.foot_orientation_cost[name] * scale)
        for name, task in self.frame_tasks.items():
            pos_key = {"pelvis": "pelvis", "foot_left": "ankle_left", "foot_right": "ankle_right"}.get(name)
            pos = targets.points[pos_key][t] if pos_key else np.zeros(3)
            quat = matrix_to_quat(targets.frames[name][t])
            task.set_target(se3(np.concatenate([quat, pos])))

    def _align_point_targets(self, targets: Targets, t: int) -> None:
        """Position-only targets: give them the body's current rotation, so the SE3 error is the plain
        position error (with a zero orientation cost but a rotation mismatch, mink's SE3 log would twist it)."""
        se3 = self.mink.SE3
        for name, task in self.point_tasks.items():
            cur = self.configuration.get_transform_frame_to_world(self.point_bodies[name], "body")
            task.set_target(se3(np.concatenate([cur.wxyz_xyz[:4], targets.points[name][t]])))

    def solve(self, targets: Targets, source: str = "") -> Motion:
        q = self._standing_q()
        q[:2] = targets.points["pelvis"][0, :2]
        self.configuration.update(q)
        return self._finish(self.solve_frames(targets, 0, fresh=True), targets, source)

    def solve_frames(self, targets: Targets, start: int, fresh: bool = False) -> np.ndarray:
        """Raw qpos (T - start, nq) of frames ``start..`` of ``targets``, each warm-started from the current
        configuration (so a stream can continue across calls); ``fresh``: the first frame gets
        ``first_iterations``."""
        cfg, mink, conf = self.config, self.mink, self.configuration
        dt = 1.0 / targets.fps
        pelvis = targets.points["pelvis"]
        out = []
        for t in range(start, targets.num_frames):
            if t > 0:  # warm start: carry the root along with the pelvis target (fast motions lag otherwise)
                q = conf.q.copy()
                q[:3] += pelvis[t] - pelvis[t - 1]
                conf.update(q)
            self._set_targets(targets, t)
            for _ in range(cfg.first_iterations if fresh and t == start else cfg.iterations):
                self._align_point_targets(targets, t)
                v = mink.solve_ik(conf, self.tasks, dt, cfg.solver, damping=cfg.damping, limits=self.limits)
                conf.integrate_inplace(v, dt)
            out.append(conf.q.copy())
        return np.asarray(out)

    def postprocess(self, qs: np.ndarray, contacts: np.ndarray):
        """Raw qpos (T, nq) -> smoothed root_pos, root_quat, dof within the joint limits, with the height
        correction (feet on the ground while in contact) applied; and that (T,) correction."""
        cfg = self.config
        root_pos, root_quat, dof = qs[:, :3].copy(), quat_continuous(qs[:, 3:7]), qs[:, 7:].copy()
        if cfg.smooth_sigma > 0 and len(qs) > 3:
            root_pos = gaussian_filter1d(root_pos, cfg.smooth_sigma, axis=0, mode="nearest")
            root_quat = gaussian_filter1d(root_quat, cfg.smooth_sigma, axis=0, mode="nearest")
            root_quat /= np.linalg.norm(root_quat, axis=1, keepdims=True)
            dof = gaussian_filter1d(dof, cfg.smooth_sigma, axis=0, mode="nearest")
        lim = joint_limits()
        dof = np.clip(dof, lim[:, 0] + cfg.limit_margin, lim[:, 1] - cfg.limit_margin)
        shift = ground_correction(root_pos, root_quat, dof, contacts, cfg.ground_blend_frames)
        root_pos[:, 2] += shift
        return root_pos, root_quat, dof, shift

    def _finish(self, qs: np.ndarray, targets: Targets, source: str) -> Motion:
        root_pos, root_quat, dof, targets.height_shift = self.postprocess(qs, targets.contacts)
        return Motion(fps=targets.fps, root_pos=root_pos, root_quat=root_quat, dof_pos=dof, source=source)


def ground_correction(root_pos, root_quat, dof, human_contacts, blend: int = 6) -> np.ndarray:
    """(T,) vertical shift: lowest sole on z = 0 while a foot is in contact, never below it, smooth between."""
    from textop.motion.contacts import sole_heights
    from textop.robot.kinematics import fk_mujoco

    pos, quat = fk_mujoco(root_pos, root_quat, dof)
    feet = body_index(FEET_BODIES)
    sole = sole_heights(pos[:, feet], quat[:, feet])  # (T, 2)
    n = len(sole)
    lowest = sole.min(axis=1)
    in_contact = human_contacts.any(axis=1)
    # During contact: the contact foot's sole goes to the ground.
    contact_sole = np.where(human_contacts, sole, np.inf).min(axis=1)
    frames = np.flatnonzero(in_contact)
    if len(frames):
        shift = np.interp(np.arange(n), frames, -contact_sole[frames])
    else:  # no contact at all (a jump clip cut mid-air): only avoid penetration
        shift = np.full(n, -min(0.0, float(np.percentile(lowest, 5))))
    if blend > 0 and n > 3:
        shift = gaussian_filter1d(shift, blend / 3.0, mode="nearest")
    # Never below the floor (after the smoothing, which could otherwise reintroduce penetration).
    shift = np.maximum(shift, -lowest)
    return shift

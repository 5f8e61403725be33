"""Per-frame motion representations the generator can be trained on: ours and the paper's baselines.

Every representation maps a Motion of T frames to T-1 feature frames (velocities are forward
differences to the next frame, as in our 69-d feature) and back, given the world root pose of the
first feature frame. Layouts follow the paper's component table (appendix, "Comparison of motion
representation components"); "body" means the 29 G1 links without the pelvis, in BODY_NAMES order;
the character frame of frame t has its origin at the root, the root's yaw, no roll or pitch.

``ours`` (69)        the TextOp feature of ``features.py`` (delegated, not re-implemented).
``beyondmimic`` (187) BeyondMimic's diffusion state: root position (3), root quaternion (4), root
                     linear (3) and angular (3) velocity, all in the window's initial character
                     frame (origin on the ground under the first root, so z stays the absolute
                     height); body positions (87) and linear velocities (87) in each frame's own
                     character frame. No joint angles, no contacts: ``decode`` recovers the joints by
                     inverse kinematics on the body positions. Six joints move no body origin of the
                     G1 (ankle roll, wrist roll, wrist yaw, both sides): they are not observable and
                     come back as the IK initial guess. Window-relative: a training primitive or a
                     streaming history is re-expressed in its own first frame (``rebase``).
``humanml3d`` (213)  HumanML3D's layout on the G1: root yaw rate (1), root xy velocity in the
                     character frame (2), root height (1), root quaternion in the character frame
                     (4, i.e. roll/pitch; the "root rotation" of the table), body positions in the
                     character frame (87), joint angles (29; the table lists joint angles, not 6D
                     rotations: a G1 joint is a hinge), body velocities in the character frame (87),
                     foot contacts (2).
``robotmdm`` (66)    RobotMDM: root height (1), root xy velocity in the character frame (2), root yaw
                     rate (1), root quaternion in the character frame (4), joint angles (29), joint
                     velocities (29). No body positions, no contacts (the Motion recomputes contacts
                     from FK with the paper's rule).

Velocities of the baselines are in SI units (m/s, rad/s at the motion's 50 Hz); ours keeps per-frame
deltas. Root yaw rate and xy velocity are integrated from the start pose exactly as ours does.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from textop.geometry import (
    array_namespace,
    quat_conj,
    quat_from_axis_angle,
    quat_mul,
    quat_normalize,
    quat_positive_w,
    quat_to_axis_angle,
    quat_to_euler,
    rotate_z,
    wrap_angle,
    yaw_quat,
)
from textop.motion import features as F69
from textop.robot.g1 import NUM_DOF

FPS = 50.0
NUM_BODIES = 29  # G1 links without the pelvis


@dataclass
class Decoded:
    """Arrays decoded from features (numpy or torch, leading batch dims allowed).

    ``dof_pos`` is None where the representation has no joint angles and no solver ran (beyondmimic
    in torch); ``contacts`` is None where it carries none; ``body_pos`` (..., T, 30, 3) world body
    positions, only where the features hold them and no joint angles (the FK losses use it)."""

    root_pos: Any
    root_quat: Any
    dof_pos: Any = None
    contacts: Any = None
    body_pos: Any = None


class Representation:
    """A per-frame motion feature: ``encode(motion) -> (T-1, dim)``, ``decode(feats, start) -> Motion``."""

    name: str = ""
    dim: int = 0
    slices: dict[str, slice] = {}
    window_relative: bool = False  # features hold a pose relative to the first frame of their window
    skeleton: str = "g1"  # the skeleton the features describe (the G1 FK losses need "g1")

    @property
    def dof_slice(self) -> slice | None:
        return self.slices.get("dof")

    @property
    def contact_slice(self) -> slice | None:
        return self.slices.get("contacts")

    # ---- to override
    def encode(self, motion) -> np.ndarray:
        """Motion (T frames, 50 Hz) -> features (T-1, dim) float64."""
        raise NotImplementedError

    def decode_arrays(self, feats, init_pos, init_yaw, dof_guess=None) -> Decoded:
        """feats (..., T, dim), init_pos (..., 3) world root of the first frame (its z is not used: the
        height is in the features), init_yaw (...) its heading -> Decoded; numpy or torch."""
        raise NotImplementedError

    def next_pose(self, feats: np.ndarray, decoded: Decoded, init_yaw: float) -> tuple[np.ndarray, float]:
        """World root position and yaw of the frame after the last one of ``feats`` (T, dim), from the
        last frame's velocities (z: the last frame's height)."""
        raise NotImplementedError

    def root_height(self, feats):
        """(..., T, dim) -> root height (..., T)."""
        return feats[..., self.slices["height"]][..., 0]

    def rebase(self, feats):
        """Re-express a window in the frame of its own first frame (identity where nothing is relative)."""
        return feats

    # ---- shared
    def decode(self, feats, start, fps: float = FPS, labels=(), source: str = "", dof_guess=None):
        """Features (T, dim) + world root pose of their first frame (``InitPose``: pos (3,), wxyz quat
        (4,); only its xy and yaw matter) -> Motion of T frames. Contacts rounded to {0, 1} where the
        representation has them, otherwise computed from FK by the Motion itself."""
        from textop.motion.motion import Motion

        feats = np.asarray(feats, dtype=np.float64)
        if feats.ndim != 2 or feats.shape[1] != self.dim:
            raise ValueError(f"{self.name} features must have shape (T, {self.dim}), got {feats.shape}")
        init_yaw = np.asarray(quat_to_euler(np.asarray(start.quat, dtype=np.float64))[2])
        d = self.decode_arrays(feats, np.asarray(start.pos, dtype=np.float64), init_yaw, dof_guess=dof_guess)
        contacts = None if d.contacts is None else (np.asarray(d.contacts) > 0.5).astype(np.float64)
        return Motion(fps=fps, root_pos=d.root_pos, root_quat=d.root_quat, dof_pos=d.dof_pos, contacts=contacts,
                      labels=list(labels), source=source)  # fmt: skip

    def __repr__(self) -> str:
        return f"<Representation {self.name} ({self.dim}-d)>"


# ------------------------------------------------------------------------------------------------ ours
class Ours(Representation):
    """The 69-d TextOp feature (``textop.motion.features``)."""

    name, dim, slices = "ours", F69.FEATURE_DIM, dict(F69.SLICES)

    def encode(self, motion) -> np.ndarray:
        return F69.motion_to_features(motion)[0]

    def decode_arrays(self, feats, init_pos, init_yaw, dof_guess=None) -> Decoded:
        pos, quat, dof, contacts = F69.decode(feats, init_pos, init_yaw)
        return Decoded(pos, quat, dof, contacts)

    def next_pose(self, feats, decoded, init_yaw):
        last_yaw = init_yaw + float(feats[:-1, F69.DYAW].sum())
        pos = decoded.root_pos[-1] + rotate_z(np.asarray(last_yaw), feats[-1, F69.DPOS])
        pos[2] = decoded.root_pos[-1, 2]
        return pos, last_yaw + float(feats[-1, F69.DYAW][0])

    def decode(self, feats, start, fps: float = FPS, labels=(), source: str = "", dof_guess=None):
        return F69.features_to_motion(feats, start, fps=fps, labels=labels, source=source)


# ------------------------------------------------------------------------------------------- helpers
def _layout(parts) -> tuple[dict[str, slice], int]:
    out, i = {}, 0
    for name, width in parts:
        out[name] = slice(i, i + width)
        i += width
    return out, i


def _yaw(q):
    return quat_to_euler(q)[2]


def _body_kinematics(motion):
    """World positions (T, 30, 3) of all bodies (pelvis first) by MuJoCo FK."""
    from textop.robot.kinematics import fk_mujoco

    return fk_mujoco(motion.root_pos, motion.root_quat, motion.dof_pos)[0]


def _local_bodies(root_pos, yaw, body_pos, fps):
    """Body positions relative to the root in each frame's character frame (T, 87) and body
    velocities to the next frame in the character frame of the first (T-1, 87)."""
    links = body_pos[:, 1:]
    rel = rotate_z(-yaw[:, None], links - root_pos[:, None])
    vel = rotate_z(-yaw[:-1, None], links[1:] - links[:-1]) * fps
    return rel.reshape(len(rel), -1)[:-1], vel.reshape(len(vel), -1)


def _cat(xp, items, axis=-1):
    return xp.concatenate(items, axis=axis) if xp is np else xp.cat(items, dim=axis)


def _integrate(xp, dyaw, dp_local, height, init_pos, init_yaw):
    """Per-frame yaw increments (..., T) and local displacements (..., T, 3) from frame t to t+1 ->
    yaw (..., T+1), root position (..., T+1, 3) (the last: the frame after the features)."""
    yaw, xy = F69.integrate_root(dyaw, dp_local, init_pos, init_yaw)
    h = _cat(xp, [height, height[..., -1:]], -1)[..., None]
    return yaw, _cat(xp, [xy, h], -1)


class _HeadingRelative(Representation):
    """Shared root part of humanml3d and robotmdm: yaw rate, xy velocity in the character frame, height,
    root quaternion without its yaw."""

    def _root_encode(self, motion):
        fps = motion.fps
        p, q = motion.root_pos, motion.root_quat
        yaw = _yaw(q)
        dyaw = wrap_angle(yaw[1:] - yaw[:-1]) * fps
        v = rotate_z(-yaw[:-1], p[1:] - p[:-1])[:, :2] * fps
        q_local = quat_positive_w(quat_mul(yaw_quat(-yaw), q))
        return yaw, {"dyaw": dyaw[:, None], "vxy": v, "height": p[:-1, 2:3], "root_quat": q_local[:-1]}

    def _root_decode(self, feats, init_pos, init_yaw, fps=FPS):
        xp = array_namespace(feats)
        s = self.slices
        dyaw = feats[..., s["dyaw"]][..., 0] / fps
        v = feats[..., s["vxy"]] / fps
        dp = _cat(xp, [v, xp.zeros_like(v[..., :1])], -1)
        yaw, pos = _integrate(xp, dyaw, dp, feats[..., s["height"]][..., 0], init_pos, init_yaw)
        quat = quat_mul(yaw_quat(yaw[..., :-1]), quat_normalize(feats[..., s["root_quat"]]))
        return yaw, pos, quat

    def decode_arrays(self, feats, init_pos, init_yaw, dof_guess=None) -> Decoded:
        _, pos, quat = self._root_decode(feats, init_pos, init_yaw)
        s = self.slices
        contacts = feats[..., s["contacts"]] if "contacts" in s else None
        return Decoded(pos[..., :-1, :], quat, feats[..., s["dof"]], contacts)

    def next_pose(self, feats, decoded, init_yaw):
        yaw, pos, _ = self._root_decode(np.asarray(feats, np.float64), np.asarray(decoded.root_pos[0], np.float64),
                                        np.asarray(init_yaw, np.float64))  # fmt: skip
        return pos[-1], float(yaw[-1])


# ----------------------------------------------------------------------------------------- robotmdm
class RobotMDM(_HeadingRelative):
    name = "robotmdm"
    slices, dim = _layout([("height", 1), ("vxy", 2), ("dyaw", 1), ("root_quat", 4), ("dof", NUM_DOF),
                           ("ddof", NUM_DOF)])  # fmt: skip

    def encode(self, motion) -> np.ndarray:
        _, r = self._root_encode(motion)
        q = motion.dof_pos
        parts = [r["height"], r["vxy"], r["dyaw"], r["root_quat"], q[:-1], (q[1:] - q[:-1]) * motion.fps]
        return np.concatenate(parts, axis=-1)


# ---------------------------------------------------------------------------------------- humanml3d
class HumanML3D(_HeadingRelative):
    name = "humanml3d"
    slices, dim = _layout([("dyaw", 1), ("vxy", 2), ("height", 1), ("root_quat", 4), ("body_pos", 3 * NUM_BODIES),
                           ("dof", NUM_DOF), ("body_vel", 3 * NUM_BODIES), ("contacts", 2)])  # fmt: skip

    def encode(self, motion) -> np.ndarray:
        yaw, r = self._root_encode(motion)
        rel, vel = _local_bodies(motion.root_pos, yaw, _body_kinematics(motion), motion.fps)
        parts = [r["dyaw"], r["vxy"], r["height"], r["root_quat"], rel, motion.dof_pos[:-1], vel, motion.contacts[:-1]]
        return np.concatenate(parts, axis=-1)


# -------------------------------------------------------------------------------------- beyondmimic
class BeyondMimic(Representation):
    name = "beyondmimic"
    slices, dim = _layout([("root_pos", 3), ("root_quat", 4), ("root_vel", 3), ("root_angvel", 3),
                           ("body_pos", 3 * NUM_BODIES), ("body_vel", 3 * NUM_BODIES)])  # fmt: skip
    window_relative = True

    def encode(self, motion) -> np.ndarray:
        fps = motion.fps
        p, q = motion.root_pos, motion.root_quat
        yaw = _yaw(q)
        origin = np.array([p[0, 0], p[0, 1], 0.0])
        pos = rotate_z(-yaw[0], p - origin)
        quat = quat_positive_w(quat_mul(yaw_quat(np.full(len(q), -yaw[0])), q))
        vel = rotate_z(-yaw[0], p[1:] - p[:-1]) * fps
        angvel = rotate_z(-yaw[0], quat_to_axis_angle(quat_mul(q[1:], quat_conj(q[:-1])))) * fps
        rel, bvel = _local_bodies(p, yaw, _body_kinematics(motion), fps)
        return np.concatenate([pos[:-1], quat[:-1], vel, angvel, rel, bvel], axis=-1)

    def root_height(self, feats):
        return feats[..., self.slices["root_pos"]][..., 2]

    def rebase(self, feats):
        xp = array_namespace(feats)
        s = self.slices
        q0 = quat_normalize(feats[..., :1, s["root_quat"]])
        yaw0 = _yaw(q0)  # (..., 1)
        p = feats[..., s["root_pos"]]
        origin = _cat(xp, [p[..., :1, :2], xp.zeros_like(p[..., :1, 2:])], -1)
        parts = [
            rotate_z(-yaw0, p - origin),
            quat_positive_w(quat_mul(yaw_quat(-yaw0), feats[..., s["root_quat"]])),
            rotate_z(-yaw0, feats[..., s["root_vel"]]),
            rotate_z(-yaw0, feats[..., s["root_angvel"]]),
            feats[..., s["body_pos"].start :],
        ]
        return _cat(xp, parts, -1)

    def _root(self, feats, init_pos, init_yaw):
        """World root pose of every frame and the transform (yaw offset, xy offset) window -> world."""
        xp = array_namespace(feats)
        s = self.slices
        q = quat_normalize(feats[..., s["root_quat"]])
        p = feats[..., s["root_pos"]]
        off_yaw = init_yaw - _yaw(q[..., 0, :])  # (...)
        zero = xp.zeros_like(off_yaw)[..., None]
        off = _cat(xp, [init_pos[..., :2] - rotate_z(off_yaw, p[..., 0, :])[..., :2], zero], -1)  # (..., 3)
        root_pos = rotate_z(off_yaw[..., None], p) + off[..., None, :]
        root_quat = quat_mul(yaw_quat(off_yaw)[..., None, :], q)
        return root_pos, root_quat, off_yaw

    def decode_arrays(self, feats, init_pos, init_yaw, dof_guess=None) -> Decoded:
        root_pos, root_quat, _ = self._root(feats, init_pos, init_yaw)
        rel = feats[..., self.slices["body_pos"]]
        rel = rel.reshape(*rel.shape[:-1], NUM_BODIES, 3)
        links = root_pos[..., None, :] + rotate_z(_yaw(root_quat)[..., None], rel)
        xp = array_namespace(feats)
        body_pos = _cat(xp, [root_pos[..., None, :], links], -2)
        if xp is not np:  # torch (losses): no IK, the FK terms use the body positions directly
            return Decoded(root_pos, root_quat, None, None, body_pos)
        dof = solve_ik(root_pos, root_quat, links, dof_guess)
        return Decoded(root_pos, root_quat, dof, None, body_pos)

    def next_pose(self, feats, decoded, init_yaw):
        feats = np.asarray(feats, np.float64)
        s = self.slices
        root_pos, root_quat, off_yaw = self._root(feats, np.asarray(decoded.root_pos[0], np.float64),
                                                  np.asarray(init_yaw, np.float64))  # fmt: skip
        pos = root_pos[-1] + rotate_z(off_yaw, feats[-1, s["root_vel"]]) / FPS
        pos[2] = root_pos[-1, 2]
        rv = rotate_z(off_yaw, feats[-1, s["root_angvel"]]) / FPS
        angle = np.linalg.norm(rv)
        axis = rv / angle if angle > 1e-12 else np.array([0.0, 0.0, 1.0])
        q = quat_mul(quat_from_axis_angle(axis, np.asarray(angle)), root_quat[-1])
        return pos, float(_yaw(q))


# ------------------------------------------------------------------------------------------------- IK
@lru_cache(maxsize=1)
def _ik_tables():
    import torch

    from textop.robot.kinematics import TorchFK

    fk = TorchFK(dtype=torch.float64)
    body_of_dof = np.zeros(NUM_DOF, dtype=np.int64)
    for b, d in enumerate(fk.dof_index):
        if d >= 0:
            body_of_dof[d] = b
    # moves[d, i]: joint d moves link i (body i + 1), i.e. the link is a strict descendant of the joint's body
    moves = np.zeros((NUM_DOF, NUM_BODIES), dtype=bool)
    for i in range(NUM_BODIES):
        b = fk.parent[i + 1]
        while b >= 0:
            if fk.dof_index[b] >= 0:
                moves[fk.dof_index[b], i] = True
            b = fk.parent[b]
    return fk, body_of_dof, moves


def solve_ik(root_pos, root_quat, targets, dof_guess=None, iters: int = 30, tol: float = 1e-5, reg: float = 1e-8):
    """Joint angles (T, 29) whose FK puts the 29 links at ``targets`` (T, 29, 3) for the given root poses.

    Levenberg-Marquardt on all frames at once (per-frame damping) with the analytic hinge Jacobian
    (axis x (p_link - p_joint)), iterates kept inside the joint limits, until every link is within ``tol``
    metres (or a frame stops improving); a tiny pull ``reg`` towards
    ``dof_guess`` (default: the G1 default pose) fixes the joints that move no link origin. Starting
    at the guess also picks the near branch of the wrists' (roll, pitch) ~ (roll + pi, -pitch) ambiguity."""
    import torch

    from textop.robot.g1 import DEFAULT_DOF_POS, joint_limits

    fk, body_of_dof, moves = _ik_tables()
    t = len(root_pos)
    rp = torch.as_tensor(np.asarray(root_pos), dtype=torch.float64)
    rq = torch.as_tensor(np.asarray(root_quat), dtype=torch.float64)
    tgt = torch.as_tensor(np.asarray(targets), dtype=torch.float64)
    guess = DEFAULT_DOF_POS if dof_guess is None else np.asarray(dof_guess, dtype=np.float64)
    lim = torch.as_tensor(joint_limits())
    q0 = torch.as_tensor(np.broadcast_to(guess, (t, NUM_DOF)).copy()).clamp(lim[:, 0], lim[:, 1])
    jb = torch.as_tensor(body_of_dof)
    axis_local = fk.axis[jb]  # (29, 3)
    mask = torch.as_tensor(moves, dtype=torch.float64)[None, :, :, None]  # (1, 29 joints, 29 links, 1)
    eye = torch.eye(NUM_DOF, dtype=torch.float64)

    def evaluate(q):
        bp, br = fk(rp, rq, q, return_matrix=True)
        r = tgt - bp[:, 1:]
        return bp, br, r, (r**2).sum((1, 2)) + reg * ((q - q0) ** 2).sum(1)

    with torch.no_grad():
        q = q0.clone()
        bp, br, r, cost = evaluate(q)
        mu = torch.full((t,), 1e-4, dtype=torch.float64)
        for _ in range(iters):
            if bool(((r.abs().amax((1, 2)) < tol) | (mu > 1e4)).all()):  # converged or stalled
                break
            links = bp[:, 1:]
            axis_w = (br[:, jb] @ axis_local[:, :, None])[..., 0]  # (T, 29, 3)
            lever = links[:, None, :, :] - bp[:, jb][:, :, None, :]  # (T, 29 joints, 29 links, 3)
            jac = torch.linalg.cross(axis_w[:, :, None, :].expand_as(lever), lever) * mask
            jac = jac.permute(0, 2, 3, 1).reshape(t, 3 * NUM_BODIES, NUM_DOF)
            jt = jac.transpose(1, 2)
            rhs = jt @ r.reshape(t, -1, 1) - reg * (q - q0)[..., None]
            dq = torch.linalg.solve(jt @ jac + (mu + reg)[:, None, None] * eye, rhs)[..., 0]
            q_new = (q + dq).clamp(lim[:, 0], lim[:, 1])
            bp_n, br_n, r_n, cost_n = evaluate(q_new)
            ok = cost_n < cost
            q = torch.where(ok[:, None], q_new, q)
            bp = torch.where(ok[:, None, None], bp_n, bp)
            br = torch.where(ok[:, None, None, None], br_n, br)
            r = torch.where(ok[:, None, None], r_n, r)
            cost = torch.where(ok, cost_n, cost)
            mu = torch.where(ok, (mu * 0.3).clamp(min=1e-12), mu * 5.0)
    return q.numpy()


# -------------------------------------------------------------------------------------------- registry
REPRESENTATIONS: dict[str, Representation] = {
    r.name: r for r in (Ours(), BeyondMimic(), HumanML3D(), RobotMDM())
}  # fmt: skip
# Features of a human skeleton (the DART+Retarget baseline): registered by their module, imported on first use.
HUMAN_REPRESENTATIONS: dict[str, Representation] = {}
_HUMAN_MODULES = {"human_bandai": "textop.baselines.human_features"}


def get_representation(name: str | Representation) -> Representation:
    if isinstance(name, Representation):
        return name
    if name in _HUMAN_MODULES and name not in HUMAN_REPRESENTATIONS:
        import importlib

        importlib.import_module(_HUMAN_MODULES[name])
    rep = REPRESENTATIONS.get(name) or HUMAN_REPRESENTATIONS.get(name)
    if rep is None:
        known = ", ".join([*REPRESENTATIONS, *_HUMAN_MODULES])
        raise ValueError(f"unknown motion representation {name!r}; choose from {known}")
    return rep

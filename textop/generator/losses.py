"""Training losses: Huber feature reconstruction, KL, and the paper's geometric losses in FK space.

Geometric terms decode predicted and ground-truth windows (same history, same canonical start pose)
to root pose + joints, run the differentiable G1 FK and compare body positions, body rotations,
joint angles, joint velocities (rad/s) and foot positions on frames where the ground truth has contact;
beyond the paper, optional ``swing`` (foot height while the data's foot swings) and ``stance`` (foot height
and slide while it does not) terms.

Per representation (``textop.motion.representations``), through its torch decode:
- ``ours``, ``humanml3d``: every term, contacts from the features' contact flags.
- ``robotmdm``: every term; it carries no contact flags, so the ground truth's contacts come from its
  FK foot positions with the paper's rule (``textop.motion.contacts``: ankle moves < sqrt(0.002) m to
  the next frame and is below 0.2 m; the last frame of the window repeats the one before).
- ``beyondmimic``: no joint angles (the decode needs IK, not differentiable here), so only the terms
  defined on body positions: ``body_trans`` on the feature's own body positions and ``contact`` with
  rule contacts; ``body_rot``, ``dof`` and ``dof_vel`` are off (logged once when the loss is built).
- ``human_bandai`` (the DART+Retarget baseline, a human skeleton): none; the G1 FK has nothing to compare.
"""

from __future__ import annotations

import logging

import torch
from torch.nn import functional as F

from textop.generator.config import LossWeights
from textop.motion.contacts import HEIGHT_THRESHOLD, SWING_SPEED, VEL_THRESHOLD
from textop.motion.features import DOF, decode
from textop.motion.representations import get_representation
from textop.robot import FEET_BODIES, body_index

log = logging.getLogger(__name__)
TERMS = ("body_trans", "body_rot", "dof", "dof_vel", "contact")


def huber(a, b):
    return F.smooth_l1_loss(a, b)


def kl_loss(mu, logvar):
    """KL(N(mu, exp(logvar)) || N(0, I)), mean over latent dims and batch."""
    return 0.5 * torch.mean(mu.pow(2) + logvar.exp() - 1.0 - logvar)


def rule_contacts(feet):
    """Ground-truth feet positions (B, T, 2, 3) -> contacts (B, T, 2) by the paper's rule."""
    disp2 = ((feet[:, 1:] - feet[:, :-1]) ** 2).sum(-1)
    disp2 = torch.cat([disp2, disp2[:, -1:]], dim=1)
    return ((disp2 < VEL_THRESHOLD) & (feet[..., 2] < HEIGHT_THRESHOLD)).to(feet.dtype)


class GeometricLoss:
    def __init__(self, weights: LossWeights, fps: float = 50.0, representation="ours"):
        from textop.robot import TorchFK

        self.w = weights
        self.fps = fps
        self.fk = TorchFK()
        self.feet = torch.as_tensor(body_index(FEET_BODIES))
        self.rep = get_representation(representation)
        self.has_dof = self.rep.dof_slice is not None
        self.terms = TERMS if self.has_dof else ("body_trans", "contact")
        if self.rep.skeleton != "g1":  # a human skeleton (DART+Retarget baseline): no G1 kinematics to compare
            self.terms = ()
            log.info("geometric losses off for %s (%s skeleton, not the G1)", self.rep.name, self.rep.skeleton)
            return
        if self.rep.name != "ours":
            off = [t for t in TERMS if t not in self.terms]
            off_note = f"; off (no joint angles in the representation): {', '.join(off)}" if off else ""
            rule = "" if self.rep.contact_slice is not None else "; ground-truth contacts by the FK rule"
            log.info("geometric losses for %s: %s%s%s", self.rep.name, ", ".join(self.terms), off_note, rule)

    def _kinematics(self, feats):
        """(B, T, D) raw -> body_pos (B, T, 30, 3), body_rot (B, T, 30, 3, 3) or None, dof or None, contacts
        or None (from a canonical start: origin, yaw 0)."""
        b = feats.shape[0]
        zeros = feats.new_zeros(b, 3)
        if self.rep.name == "ours":
            pos, quat, dof, contacts = decode(feats, zeros, feats.new_zeros(b))
        else:
            d = self.rep.decode_arrays(feats, zeros, feats.new_zeros(b))
            pos, quat, dof, contacts = d.root_pos, d.root_quat, d.dof_pos, d.contacts
            if dof is None:
                return d.body_pos, None, None, contacts
        body_pos, body_rot = self.fk(pos, quat, dof, return_matrix=True)
        return body_pos, body_rot, dof, contacts

    def __call__(self, pred_raw, gt_raw, history: int) -> dict[str, torch.Tensor]:
        """pred_raw/gt_raw (B, H+F, D) denormalised windows sharing the first H frames."""
        if not self.terms:
            return {}
        pp, pr, pd, _ = self._kinematics(pred_raw)
        gp, gr, gd, gc = self._kinematics(gt_raw)
        f = slice(history, None)
        out = {"body_trans": huber(pp[:, f], gp[:, f])}
        if pd is not None:
            out["body_rot"] = huber(pr[:, f], gr[:, f])
            out["dof"] = huber(pd[:, f], gd[:, f])
            # velocity across the history boundary too: penalises a jump at the primitive seam
            pv = (pd[:, history - 1 :][:, 1:] - pd[:, history - 1 :][:, :-1]) * self.fps
            gv = (gd[:, history - 1 :][:, 1:] - gd[:, history - 1 :][:, :-1]) * self.fps
            out["dof_vel"] = huber(pv, gv)
        if gc is None:
            gc = rule_contacts(gp[:, :, self.feet].detach())
        contact = gc[:, f]  # (B, F, 2) ground-truth contact flags
        feet_p, feet_g = pp[:, f][:, :, self.feet], gp[:, f][:, :, self.feet]
        per = F.smooth_l1_loss(feet_p, feet_g, reduction="none").mean(-1)  # (B, F, 2)
        out["contact"] = (per * contact).sum() / contact.sum().clamp(min=1.0)
        if self.w.swing or self.w.stance:
            step_g = self._foot_steps(gp, history)
            swing = torch.linalg.vector_norm(step_g, dim=-1) * self.fps > SWING_SPEED  # (B, F, 2)
        if self.w.swing:
            height = F.smooth_l1_loss(feet_p[..., 2], feet_g[..., 2], reduction="none")  # (B, F, 2)
            out["swing"] = (height * swing).sum() / swing.sum().clamp(min=1.0)
        if self.w.stance:
            err = (feet_p[..., 2] - feet_g[..., 2]).abs() + (self._foot_steps(pp, history) - step_g).abs().sum(-1)
            stance = ~swing
            out["stance"] = (err * stance).sum() / stance.sum().clamp(min=1.0)
        return out

    def _foot_steps(self, body_pos, history: int) -> torch.Tensor:
        """(B, F, 2, 2): each foot's horizontal move into every predicted frame (from the last history frame on)."""
        feet = body_pos[:, history - 1 :, self.feet, :2]
        return feet[:, 1:] - feet[:, :-1]

    def total(self, terms: dict[str, torch.Tensor]) -> torch.Tensor:
        w = self.w
        if not self.terms:
            return 0.0
        if not self.has_dof:
            return w.body_trans * terms["body_trans"] + w.contact * terms["contact"]
        return (
            w.body_trans * terms["body_trans"] + w.body_rot * terms["body_rot"] + w.dof * terms["dof"]
            + w.dof_vel * terms["dof_vel"] + w.contact * terms["contact"] + w.swing * terms.get("swing", 0.0)
            + w.stance * terms.get("stance", 0.0)
        )  # fmt: skip


__all__ = ["huber", "kl_loss", "rule_contacts", "GeometricLoss", "DOF"]

"""Training losses: Huber feature reconstruction, KL, and the paper's geometric losses in FK space.

Geometric terms decode predicted and ground-truth windows (same history, same canonical start pose)
to root pose + joints, run the differentiable G1 FK and compare body positions, body rotations,
joint angles, joint velocities (rad/s) and foot positions on frames where the ground truth has contact.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from textop.generator.config import LossWeights
from textop.motion.features import DOF, decode
from textop.robot import FEET_BODIES, body_index


def huber(a, b):
    return F.smooth_l1_loss(a, b)


def kl_loss(mu, logvar):
    """KL(N(mu, exp(logvar)) || N(0, I)), mean over latent dims and batch."""
    return 0.5 * torch.mean(mu.pow(2) + logvar.exp() - 1.0 - logvar)


class GeometricLoss:
    def __init__(self, weights: LossWeights, fps: float = 50.0):
        from textop.robot import TorchFK

        self.w = weights
        self.fps = fps
        self.fk = TorchFK()
        self.feet = torch.as_tensor(body_index(FEET_BODIES))

    def _kinematics(self, feats):
        b = feats.shape[0]
        zeros = feats.new_zeros(b, 3)
        pos, quat, dof, _ = decode(feats, zeros, feats.new_zeros(b))
        body_pos, body_rot = self.fk(pos, quat, dof, return_matrix=True)
        return body_pos, body_rot, dof

    def __call__(self, pred_raw, gt_raw, history: int) -> dict[str, torch.Tensor]:
        """pred_raw/gt_raw (B, H+F, 69) denormalised windows sharing the first H frames."""
        pp, pr, pd = self._kinematics(pred_raw)
        gp, gr, gd = self._kinematics(gt_raw)
        f = slice(history, None)
        out = {
            "body_trans": huber(pp[:, f], gp[:, f]),
            "body_rot": huber(pr[:, f], gr[:, f]),
            "dof": huber(pd[:, f], gd[:, f]),
        }
        # velocity across the history boundary too: penalises a jump at the primitive seam
        pv = (pd[:, history - 1 :][:, 1:] - pd[:, history - 1 :][:, :-1]) * self.fps
        gv = (gd[:, history - 1 :][:, 1:] - gd[:, history - 1 :][:, :-1]) * self.fps
        out["dof_vel"] = huber(pv, gv)
        contact = gt_raw[:, f, 5:7]  # (B, F, 2) ground-truth contact flags
        feet_p, feet_g = pp[:, f][:, :, self.feet], gp[:, f][:, :, self.feet]
        per = F.smooth_l1_loss(feet_p, feet_g, reduction="none").mean(-1)  # (B, F, 2)
        out["contact"] = (per * contact).sum() / contact.sum().clamp(min=1.0)
        return out

    def total(self, terms: dict[str, torch.Tensor]) -> torch.Tensor:
        w = self.w
        return (
            w.body_trans * terms["body_trans"] + w.body_rot * terms["body_rot"] + w.dof * terms["dof"]
            + w.dof_vel * terms["dof_vel"] + w.contact * terms["contact"]
        )  # fmt: skip


__all__ = ["huber", "kl_loss", "GeometricLoss", "DOF"]

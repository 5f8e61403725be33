"""The two training objectives of the generator (VAE reconstruction, latent denoising), each over N_prim
primitives rolled out with the paper's scheduled sampling."""

from __future__ import annotations

import torch
from torch import nn

from textop.generator.diffusion import q_sample
from textop.generator.losses import GeometricLoss, huber, kl_loss
from textop.generator.model import MotionGenerator


def _accumulate(terms: dict, parts: dict, geo, gen, hist, pred, fut, d) -> None:
    """Add one primitive's losses (its own + the FK terms on denormalised frames) to the per-sample mean."""
    parts.update(
        geo(gen.denormalize(torch.cat([hist, pred], 1)), gen.denormalize(torch.cat([hist, fut], 1)), d.history)
    )
    for n, v in parts.items():
        terms[n] = terms.get(n, 0.0) + v / d.num_primitives


def _windows(x, k: int, history: int, future: int):
    s = k * future
    return x[:, s : s + history], x[:, s + history : s + history + future]


def split_primitive(gen: MotionGenerator, windows, x, k: int, d):
    """Normalised (history, future) of primitive k; window-relative representations rebase it first."""
    rep = gen.representation
    if not rep.window_relative:
        return _windows(x, k, d.history, d.future)
    s = k * d.future
    w = gen.normalize(rep.rebase(windows[:, s : s + d.history + d.future]))
    return w[:, : d.history], w[:, d.history :]


def _next_history(gen: MotionGenerator, pred, history: int):
    """The last frames of a prediction as the next primitive's (normalised, detached) history."""
    prev = pred[:, -history:].detach()
    if gen.representation.window_relative:
        prev = gen.normalize(gen.representation.rebase(gen.denormalize(prev)))
    return prev


class _Objective(nn.Module):
    """What both stages hold: the generator (not a submodule: DDP must only see the trained
    parameters), the geometric loss and the config."""

    def __init__(self, gen: MotionGenerator, geo: GeometricLoss):
        super().__init__()
        self.__dict__["g"] = gen
        self.geo = geo
        self.cfg = gen.config

    def rollout(self, windows, rollout, primitive) -> dict[str, torch.Tensor]:
        """The per-sample mean of each loss term over the N_prim primitives of ``windows``.

        ``primitive(k, hist, fut) -> (pred, fut, parts)`` predicts primitive k (returning the future it is
        scored against and its own loss terms); where ``rollout[:, k]``, the next primitive's history is the
        last predicted frames (detached) instead of the real ones (scheduled sampling)."""
        d = self.cfg.data
        x = self.g.normalize(windows)
        terms: dict[str, torch.Tensor] = {}
        prev = None
        for k in range(d.num_primitives):
            hist, fut = split_primitive(self.g, windows, x, k, d)
            if prev is not None:
                hist = torch.where(rollout[:, k, None, None], prev, hist)
            pred, fut, parts = primitive(k, hist, fut)
            prev = _next_history(self.g, pred, d.history)
            _accumulate(terms, parts, self.geo, self.g, hist, pred, fut, d)
        return terms


class VAEObjective(_Objective):
    """Loss over N_prim consecutive primitives; history of primitive k>0 is, where ``rollout[:, k]``,
    the last frames the VAE reconstructed for primitive k-1 (detached)."""

    def __init__(self, gen: MotionGenerator, geo: GeometricLoss):
        super().__init__(gen, geo)
        self.vae = gen.vae

    def forward(self, windows, rollout, eps):
        w = self.cfg.loss

        def primitive(k, hist, fut):
            mu, logvar = self.vae.encode(torch.cat([hist, fut], 1))
            pred = self.vae.decode(hist, mu + torch.exp(0.5 * logvar) * eps[:, k])
            return pred, fut, {"rec": huber(pred, fut), "kl": kl_loss(mu, logvar)}

        terms = self.rollout(windows, rollout, primitive)
        total = w.rec * terms["rec"] + w.kl * terms["kl"] + self.geo.total(terms)
        return total, terms


class LDMObjective(_Objective):
    """Denoiser loss on the frozen VAE: Huber on z0 ('simple'), decoded features ('rec') and FK terms.

    ``learn`` (B, N_prim) bool, optional: primitives where it is False get their own prediction as target,
    so no loss and no gradient (``data.canonical_side``: left-side texts are learnt from the mirror copies)."""

    def __init__(self, gen: MotionGenerator, geo: GeometricLoss):
        super().__init__(gen, geo)
        self.denoiser = gen.denoiser

    def forward(self, windows, text, k_steps, noise, rollout, learn=None):
        w = self.cfg.loss
        vae, sched = self.g.vae, self.g.schedule

        def primitive(k, hist, fut):
            with torch.no_grad():
                z0 = vae.encode(torch.cat([hist, fut], 1))[0] / vae.latent_std
            zk = q_sample(sched, z0, k_steps[:, k], noise[:, k])
            z0_hat = self.denoiser(zk, k_steps[:, k], hist, text[:, k])
            pred = vae.decode(hist, z0_hat * vae.latent_std)
            if learn is not None:
                z0 = torch.where(learn[:, k, None, None], z0, z0_hat.detach())
                fut = torch.where(learn[:, k, None, None], fut, pred.detach())
            return pred, fut, {"simple": huber(z0_hat, z0), "rec": huber(pred, fut)}

        terms = self.rollout(windows, rollout, primitive)
        total = w.simple * terms["simple"] + w.rec * terms["rec"] + self.geo.total(terms)
        return total, terms

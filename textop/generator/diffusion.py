"""DDPM with few steps for the latent denoiser: cosine betas, q-sample, the paper's reverse step, CFG.

Pure functions of a ``Schedule`` (tensors indexed by k-1 for k = 1..K) so the maths is testable on
its own. The denoiser predicts z0; the reverse step first converts it to epsilon, then applies
z_{k-1} = (z_k - beta_k / sqrt(1 - abar_k) * eps) / sqrt(alpha_k) + sigma_k * noise, sigma_k^2 = beta_k
(paper), with no noise added at the last step (k = 1), as DDPM does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

from textop.generator.config import DiffusionConfig


def cosine_alpha_bar(t, s: float = 0.008):
    return math.cos((t + s) / (1 + s) * math.pi / 2) ** 2


@dataclass
class Schedule:
    betas: torch.Tensor  # (K,) float64, beta_k for k = 1..K
    sigmas: torch.Tensor  # (K,) std of the noise added by the step from k to k-1
    cfg_scale: float = 5.0

    @property
    def steps(self) -> int:
        return len(self.betas)

    @property
    def alphas(self) -> torch.Tensor:
        return 1.0 - self.betas

    @property
    def alpha_bars(self) -> torch.Tensor:
        return torch.cumprod(self.alphas, 0)

    @property
    def alpha_bars_prev(self) -> torch.Tensor:
        return torch.cat([torch.ones(1, dtype=self.betas.dtype), self.alpha_bars[:-1]])

    @classmethod
    def from_config(cls, cfg: DiffusionConfig) -> Schedule:
        if cfg.steps < 1:
            raise ValueError(f"diffusion steps must be >= 1, got {cfg.steps}")
        if cfg.schedule == "cosine":
            k = cfg.steps
            betas = [
                min(1 - cosine_alpha_bar(i / k, cfg.cosine_s) / cosine_alpha_bar((i - 1) / k, cfg.cosine_s),
                    cfg.max_beta)
                for i in range(1, k + 1)
            ]  # fmt: skip
        elif cfg.schedule == "linear":
            scale = 1000 / cfg.steps
            betas = torch.linspace(scale * 1e-4, scale * 0.02, cfg.steps).tolist()
        else:
            raise ValueError(f"unknown beta schedule {cfg.schedule!r} (cosine, linear)")
        b = torch.tensor(betas, dtype=torch.float64)
        abar = torch.cumprod(1 - b, 0)
        abar_prev = torch.cat([torch.ones(1, dtype=b.dtype), abar[:-1]])
        if cfg.variance == "beta":
            var = b.clone()
        elif cfg.variance == "posterior":
            var = b * (1 - abar_prev) / (1 - abar)
        else:
            raise ValueError(f"unknown variance {cfg.variance!r} (beta, posterior)")
        var[0] = 0.0  # no noise on the final step to z0
        return cls(b, var.sqrt(), cfg.cfg_scale)

    def coefficients(self, dtype=torch.float32) -> dict[str, torch.Tensor]:
        """Per-step constants of the reverse step in the stable posterior-mean form (index k-1)."""
        b, abar, abar_prev = self.betas, self.alpha_bars, self.alpha_bars_prev
        return {
            "sqrt_abar": abar.sqrt().to(dtype),
            "sqrt_1m_abar": (1 - abar).sqrt().to(dtype),
            # mean = c0 * z0_hat + ck * z_k (algebraically equal to the paper's eps form)
            "c0": (b * abar_prev.sqrt() / (1 - abar)).to(dtype),
            "ck": ((1 - b).sqrt() * (1 - abar_prev) / (1 - abar)).to(dtype),
            "sigma": self.sigmas.to(dtype),
        }


def q_sample(sched: Schedule, z0: torch.Tensor, k: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
    """z_k = sqrt(abar_k) z0 + sqrt(1 - abar_k) eps for integer k in 1..K (per batch row)."""
    if torch.any(k < 1) or torch.any(k > sched.steps):
        raise ValueError(f"k must be in 1..{sched.steps}")
    c = sched.coefficients(z0.dtype)
    shape = (-1,) + (1,) * (z0.dim() - 1)
    return c["sqrt_abar"][k - 1].view(shape) * z0 + c["sqrt_1m_abar"][k - 1].view(shape) * noise


def predict_eps(sched: Schedule, z_k, k: int, z0_hat):
    abar = sched.alpha_bars[k - 1].item()
    return (z_k - math.sqrt(abar) * z0_hat) / math.sqrt(1 - abar)


def step_eps_form(sched: Schedule, z_k, k: int, z0_hat, noise):
    """The paper's formula verbatim (reference for tests; ill-conditioned when alpha_K ~ 0)."""
    a = sched.alphas[k - 1].item()
    b = sched.betas[k - 1].item()
    abar = sched.alpha_bars[k - 1].item()
    eps = predict_eps(sched, z_k, k, z0_hat)
    return (z_k - b / math.sqrt(1 - abar) * eps) / math.sqrt(a) + sched.sigmas[k - 1].item() * noise


def step(sched: Schedule, z_k, k: int, z0_hat, noise, coeffs: dict | None = None):
    """One reverse step k -> k-1 given the predicted clean latent (posterior-mean form)."""
    c = coeffs or sched.coefficients(z_k.dtype)
    i = k - 1
    return c["c0"][i] * z0_hat + c["ck"][i] * z_k + c["sigma"][i] * noise


def guided(pred_fn: Callable, z_k, k: int, cond, null, scale: float, weights=None):
    """Classifier-free guidance with one batched call: rows [cond; null] -> null + s (cond - null). With
    ``weights`` (m,), ``cond`` holds m conditions of one sample (batch 1), composed as
    null + s sum_i w_i (cond_i - null) (composable diffusion, Liu et al. 2022)."""
    if weights is None:
        n = z_k.shape[0]
        out = pred_fn(torch.cat([z_k, z_k]), k, torch.cat([cond, null]))
        c, u = out[:n], out[n:]
        return u + scale * (c - u)
    m = cond.shape[0]
    out = pred_fn(z_k.expand(m + 1, *z_k.shape[1:]), k, torch.cat([cond, null]))
    c, u = out[:m], out[m:]
    w = weights.to(c.dtype).reshape(m, *([1] * (c.dim() - 1)))
    return u + scale * (w * (c - u)).sum(0, keepdim=True)


def sample(
    sched: Schedule,
    pred_fn: Callable,
    shape,
    cond,
    null=None,
    scale: float | None = None,
    generator: torch.Generator | None = None,
    noises: torch.Tensor | None = None,
    weights: torch.Tensor | None = None,
):
    """Full K-step ancestral sampling; ``pred_fn(z_k, k, text) -> z0_hat``. ``noises`` (K, *shape)
    overrides the random draws (index 0 = z_K, index j = the noise of step K-j+1) for exact replay;
    ``weights``: ``cond`` is a composition of that many conditions (see ``guided``)."""
    scale = sched.cfg_scale if scale is None else scale
    if noises is None:
        noises = torch.randn((sched.steps, *shape), generator=generator, dtype=cond.dtype)
    c = sched.coefficients(cond.dtype)
    z = noises[0]
    use_cfg = null is not None and (scale != 1.0 or weights is not None)
    for j, k in enumerate(range(sched.steps, 0, -1)):
        z0_hat = guided(pred_fn, z, k, cond, null, scale, weights) if use_cfg else pred_fn(z, k, cond)
        noise = noises[j + 1] if k > 1 else torch.zeros_like(z)
        z = step(sched, z, k, z0_hat, noise, c)
    return z

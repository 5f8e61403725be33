"""The VAE (distribution tokens + U-Net-style skip transformer) and the latent denoiser of TextOp.

Own small post-norm transformer layer (plain matmul attention) instead of nn.TransformerEncoderLayer:
its fused CPU fast path is not exportable to ONNX and costs more than it saves on 5-12 tokens.
All modules take batch-first tensors of NORMALISED features, ``feat_dim`` wide (69 for our representation,
the width of ``textop.motion.representations`` for the baselines).
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

from textop.generator.config import DenoiserConfig, TransformerConfig, VAEConfig
from textop.motion.features import FEATURE_DIM


class Layer(nn.Module):
    """Post-norm transformer encoder layer (GELU), as the paper's nn.TransformerEncoder default."""

    def __init__(self, d: int, ff: int, heads: int, dropout: float):
        super().__init__()
        if d % heads:
            raise ValueError(f"d_model {d} must be divisible by heads {heads}")
        self.heads = heads
        self.qkv = nn.Linear(d, 3 * d)
        self.proj = nn.Linear(d, d)
        self.fc1 = nn.Linear(d, ff)
        self.fc2 = nn.Linear(ff, d)
        self.ln1 = nn.LayerNorm(d)
        self.ln2 = nn.LayerNorm(d)
        self.drop = nn.Dropout(dropout)

    def forward(self, x):
        b, t, d = x.shape
        q, k, v = self.qkv(x).view(b, t, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        att = torch.softmax((q @ k.transpose(-1, -2)) * (1.0 / math.sqrt(d // self.heads)), dim=-1)
        a = (self.drop(att) @ v).transpose(1, 2).reshape(b, t, d)
        x = self.ln1(x + self.drop(self.proj(a)))
        return self.ln2(x + self.drop(self.fc2(self.drop(F.gelu(self.fc1(x))))))


class SkipTransformer(nn.Module):
    """(n-1)/2 input layers, 1 middle, (n-1)/2 output layers fed Linear([x, skip]); final LayerNorm."""

    def __init__(self, cfg: TransformerConfig):
        super().__init__()
        if cfg.layers < 1 or cfg.layers % 2 == 0:
            raise ValueError(f"a skip transformer needs an odd layer count, got {cfg.layers}")
        half = (cfg.layers - 1) // 2
        mk = lambda: Layer(cfg.d_model, cfg.ff_dim, cfg.heads, cfg.dropout)  # noqa: E731
        self.inp = nn.ModuleList(mk() for _ in range(half))
        self.mid = mk()
        self.out = nn.ModuleList(mk() for _ in range(half))
        self.merge = nn.ModuleList(nn.Linear(2 * cfg.d_model, cfg.d_model) for _ in range(half))
        self.norm = nn.LayerNorm(cfg.d_model)

    def forward(self, x):
        skips = []
        for layer in self.inp:
            x = layer(x)
            skips.append(x)
        x = self.mid(x)
        for layer, merge in zip(self.out, self.merge, strict=True):
            x = layer(merge(torch.cat([x, skips.pop()], dim=-1)))
        return self.norm(x)


def _xavier(module: nn.Module) -> None:
    for p in module.parameters():
        if p.dim() > 1:
            nn.init.xavier_uniform_(p)


class MotionVAE(nn.Module):
    """Encoder: [mu, logvar tokens] + (history + future) frames -> N(mu, exp(logvar)) over latent tokens.
    Decoder: [z tokens] + history frames + future queries -> future frames (normalised features)."""

    def __init__(self, cfg: VAEConfig, history: int = 2, future: int = 8, feat_dim: int = FEATURE_DIM):
        super().__init__()
        self.cfg, self.history, self.future, self.feat_dim = cfg, history, future, feat_dim
        d, n_lat = cfg.net.d_model, cfg.latent_tokens
        self.frame_in = nn.Linear(feat_dim, d)
        self.dist_tokens = nn.Parameter(torch.randn(2 * n_lat, d) * 0.02)
        self.enc_pos = nn.Parameter(torch.empty(2 * n_lat + history + future, d).uniform_(-0.1, 0.1))
        self.encoder = SkipTransformer(cfg.net)
        self.to_mu = nn.Linear(d, cfg.latent_dim)
        self.to_logvar = nn.Linear(d, cfg.latent_dim)
        self.z_in = nn.Linear(cfg.latent_dim, d)
        self.hist_in = nn.Linear(feat_dim, d)
        self.queries = nn.Parameter(torch.zeros(future, d))
        self.dec_pos = nn.Parameter(torch.empty(n_lat + history + future, d).uniform_(-0.1, 0.1))
        self.decoder = SkipTransformer(cfg.net)
        self.frame_out = nn.Linear(d, feat_dim)
        for m in (self.encoder, self.decoder):
            _xavier(m)
        self.register_buffer("latent_std", torch.ones(()))  # set after VAE training; the LDM sees z / std

    def encode(self, frames):
        """frames (B, H+F, D) -> mu, logvar (B, L, latent_dim)."""
        b, n_lat = frames.shape[0], self.cfg.latent_tokens
        x = torch.cat([self.dist_tokens.expand(b, -1, -1), self.frame_in(frames)], dim=1) + self.enc_pos
        h = self.encoder(x)
        mu = self.to_mu(h[:, :n_lat])
        logvar = self.to_logvar(h[:, n_lat : 2 * n_lat]).clamp(-self.cfg.logvar_clamp, self.cfg.logvar_clamp)
        return mu, logvar

    def decode(self, history, z):
        """history (B, H, D), z (B, L, latent_dim) -> future (B, F, D)."""
        b = history.shape[0]
        x = torch.cat([self.z_in(z), self.hist_in(history), self.queries.expand(b, -1, -1)], dim=1)
        h = self.decoder(x + self.dec_pos)
        return self.frame_out(h[:, -self.future :])


def sinusoidal(positions: torch.Tensor, dim: int) -> torch.Tensor:
    """Sinusoidal embedding (..., dim) of integer or real positions."""
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32, device=positions.device) / half)
    ang = positions.to(torch.float32)[..., None] * freqs
    return torch.cat([torch.sin(ang), torch.cos(ang)], dim=-1)


class Denoiser(nn.Module):
    """Tokens [timestep, text, history frames, noisy latent(s)] + sinusoidal positions -> z0 from the
    latent tokens. Timesteps k are 1..K."""

    def __init__(self, cfg: DenoiserConfig, latent_dim: int, latent_tokens: int = 1, history: int = 2,
                 feat_dim: int = FEATURE_DIM):  # fmt: skip
        super().__init__()
        self.cfg, self.latent_dim, self.latent_tokens = cfg, latent_dim, latent_tokens
        d = cfg.net.d_model
        self.t_mlp = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))
        self.text_in = nn.Linear(cfg.text_dim, d)
        self.hist_in = nn.Linear(feat_dim, d)
        self.z_in = nn.Linear(latent_dim, d)
        self.register_buffer("pos", sinusoidal(torch.arange(2 + history + latent_tokens), d), persistent=False)
        self.layers = nn.ModuleList(
            Layer(d, cfg.net.ff_dim, cfg.net.heads, cfg.net.dropout) for _ in range(cfg.net.layers)
        )
        self.out = nn.Linear(d, latent_dim)
        _xavier(self)

    def forward(self, z_k, k, history, text):
        """z_k (B, L, latent), k (B,) ints in 1..K, history (B, H, D), text (B, text_dim)."""
        d = self.cfg.net.d_model
        t = self.t_mlp(sinusoidal(k, d))[:, None]
        x = torch.cat([t, self.text_in(text)[:, None], self.hist_in(history), self.z_in(z_k)], dim=1) + self.pos
        for layer in self.layers:
            x = layer(x)
        return self.out(x[:, -self.latent_tokens :])

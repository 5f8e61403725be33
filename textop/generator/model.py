"""``MotionGenerator``: VAE + denoiser + feature statistics + config, saved as one inference file.

The per-frame representation is ``config.data.representation`` (files without it: ``ours``); it fixes
the feature width of the networks and of the statistics.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from torch import nn

from textop.errors import TextopError
from textop.generator.config import GeneratorConfig
from textop.generator.diffusion import Schedule
from textop.generator.models import Denoiser, MotionVAE
from textop.motion.features import FeatureStats
from textop.motion.representations import get_representation

MODEL_FORMAT = 1


class GeneratorFileError(TextopError, ValueError):
    """A model file that is missing, truncated or of another format."""


class MotionGenerator(nn.Module):
    def __init__(self, config: GeneratorConfig, stats: FeatureStats | None = None):
        super().__init__()
        self.config = config
        d = config.data
        self.representation = rep = get_representation(d.representation)
        self.vae = MotionVAE(config.vae, d.history, d.future, feat_dim=rep.dim)
        self.denoiser = Denoiser(config.denoiser, config.vae.latent_dim, config.vae.latent_tokens, d.history,
                                 feat_dim=rep.dim)  # fmt: skip
        mean = np.zeros(rep.dim) if stats is None else stats.mean
        std = np.ones(rep.dim) if stats is None else stats.std
        self.register_buffer("feat_mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("feat_std", torch.as_tensor(std, dtype=torch.float32))
        self.schedule = Schedule.from_config(config.diffusion)
        self.meta: dict = {}

    @property
    def stats(self) -> FeatureStats:
        return FeatureStats(self.feat_mean.double().numpy(), self.feat_std.double().numpy())

    def normalize(self, x):
        return (x - self.feat_mean) / self.feat_std

    def denormalize(self, x):
        return x * self.feat_std + self.feat_mean

    def save(self, path: str | os.PathLike, meta: dict | None = None) -> None:
        from textop.motion.motion import atomic_write

        payload = {
            "format": MODEL_FORMAT,
            "config": self.config.to_dict(),
            "state_dict": self.state_dict(),
            "meta": {**self.meta, **(meta or {})},
        }
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, lambda tmp: torch.save(payload, tmp))

    @classmethod
    def load(cls, path: str | os.PathLike) -> MotionGenerator:
        path = Path(path)
        if not path.is_file():
            raise GeneratorFileError(f"generator model not found: {path}")
        try:
            payload = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # noqa: BLE001 - any unpickling failure means a bad file
            raise GeneratorFileError(f"cannot read generator model {path}: {e}") from e
        if not isinstance(payload, dict) or payload.get("format") != MODEL_FORMAT:
            raise GeneratorFileError(f"{path} is not a textop generator model (format {MODEL_FORMAT})")
        model = cls(GeneratorConfig.from_dict(payload["config"]))
        model.load_state_dict(payload["state_dict"])
        model.meta = payload.get("meta", {})
        return model.eval()


def bundled_model_path() -> Path:
    from textop.bundled import ASSETS

    return ASSETS / "generator" / "model.pt"

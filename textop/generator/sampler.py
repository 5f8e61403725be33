"""One primitive from the model: 2 history frames + a text embedding -> the next 8 feature frames, by K-step
guided diffusion then the VAE decoder (torch, or the exported ONNX session), seeded; and the vocabulary a model's
commands are understood against. What every streaming generator shares (textop.generator.stream builds on it)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import torch

from textop.generator.diffusion import sample
from textop.generator.model import MotionGenerator
from textop.generator.symmetry import feature_mirror, latent_mirror
from textop.motion.motion import Motion


@dataclass
class Primitive:
    features: np.ndarray  # (8, D) raw (denormalised) features of the model's representation: the next history
    motion: Motion  # the 8 frames, world frame
    ms: float  # wall time of this step (text lookup + sampling + decode)


class PrimitiveSampler:
    """What every streaming generator shares: the model, its text encoder, the guidance scale, seeded
    noise and the normalised model call (torch, or an ONNX session once a subclass opens one)."""

    def __init__(self, model: MotionGenerator, seed: int = 0, cfg_scale: float | None = None, text_encoder=None):
        self.model = model.eval()
        self.rep = model.representation
        cfg = model.config
        self.history_len, self.future_len = cfg.data.history, cfg.data.future
        self.cfg_scale = cfg.diffusion.cfg_scale if cfg_scale is None else float(cfg_scale)
        self.seed = seed
        if text_encoder is None:
            from textop.text import get_encoder

            text_encoder = get_encoder(cfg.text_encoder)
        if text_encoder.dim != cfg.denoiser.text_dim:
            raise ValueError(f"text encoder gives {text_encoder.dim}-d, model expects {cfg.denoiser.text_dim}-d")
        self.text_encoder = text_encoder
        self._sched = model.schedule
        self._noise_shape = (1, cfg.vae.latent_tokens, cfg.vae.latent_dim)
        self._session = None
        self.gen = torch.Generator().manual_seed(seed)

    @functools.cached_property
    def vocabulary(self):
        """The model's training texts, embedded once (textop.text.understand.Vocabulary); None if it lists none."""
        return model_vocabulary(self.model, self.text_encoder)

    def noises(self) -> torch.Tensor:
        return torch.randn((self._sched.steps, *self._noise_shape), generator=self.gen)

    @torch.inference_mode()
    def sample_features(self, history_raw: np.ndarray, text_emb: np.ndarray, noises: torch.Tensor,
                        mirror: float = 0.0, weights: np.ndarray | None = None,
                        scale: float | None = None) -> np.ndarray:  # fmt: skip
        """Normalised model call: raw history (H, D) + embedding (E,) -> raw future (F, D); ``mirror`` 1: averaged
        with its mirror image (see ``sample_future``); ``weights`` (m,): ``text_emb`` (m, E) is a composition;
        ``scale``: the guidance scale of this call (default ``cfg_scale``)."""
        m = self.model
        scale = self.cfg_scale if scale is None else float(scale)
        hist = m.normalize(torch.from_numpy(history_raw)[None])
        text = text_emb if weights is not None else text_emb[None]
        if self._session is not None:
            fut = self._session.run(hist.numpy(), text, noises.numpy(), scale, mirror, weights)
            return m.denormalize(torch.from_numpy(fut))[0].numpy()
        w = None if weights is None else torch.from_numpy(np.asarray(weights, dtype=np.float32))
        fut = sample_future(m, hist, torch.from_numpy(text), noises, scale, mirror, w)
        return m.denormalize(fut)[0].numpy()


def model_vocabulary(model, text_encoder=None, threshold: float | None = None):
    """The model's training texts and their known phrasings (textop.text.paraphrase) as a
    textop.text.understand.Vocabulary (what a command is understood as); None for a model that lists no texts
    (untrained, or saved before models kept their texts)."""
    from textop.text import get_encoder
    from textop.text.paraphrase import UNSUPPORTED, paraphrases
    from textop.text.understand import DEFAULT_THRESHOLD, Vocabulary

    texts = model.meta.get("texts") or []
    if not texts:
        return None
    encoder = text_encoder or get_encoder(model.config.text_encoder)
    aliases = {p: t for t in texts for p in paraphrases(t)}
    return Vocabulary(encoder, texts, DEFAULT_THRESHOLD if threshold is None else threshold, aliases, UNSUPPORTED)


def sample_future(model: MotionGenerator, hist_n, text, noises, cfg_scale: float, mirror=None, weights=None):
    """Torch path: K-step CFG sampling of z0 then VAE decode; all tensors normalised, batch 1. ``mirror``, a
    weight of 0 or 1 (a tensor in the ONNX graph), averages the denoiser's and the decoder's predictions with
    their mirror images (textop.generator.symmetry); it needs the model's latent mirror and is ignored without.
    ``weights`` (m,): ``text`` (m, T) is a composition of m texts (textop.generator.compose)."""
    den, vae = model.denoiser, model.vae
    text = text.to(hist_n.dtype)
    null = torch.zeros_like(text if weights is None else text[:1])  # a composition has one null row
    b = hist_n.shape[0]
    lm = None if mirror is None or (isinstance(mirror, (int, float)) and mirror == 0) else latent_mirror(model)
    if lm is None:

        def pred(z, k, txt):
            n = z.shape[0]
            h = hist_n if n == b else hist_n.expand(n, -1, -1)
            return den(z, torch.full((n,), k, dtype=torch.long), h, txt)

        z0 = sample(model.schedule, pred, noises.shape[1:], text, null, cfg_scale, noises=noises, weights=weights)
        return vae.decode(hist_n, z0 * vae.latent_std)

    fa, fb = feature_mirror(model)
    hist_m = hist_n @ fa + fb
    mat = torch.from_numpy(lm.matrix).float()
    center = torch.from_numpy(lm.center).float()
    sqrt_abar = model.schedule.alpha_bars.sqrt().float()
    w = torch.as_tensor(mirror, dtype=hist_n.dtype) * 0.5

    def reflect(z, scale):  # z_k = s z0 + noise: the centre scales with z0, the noise maps to noise
        flat = z.reshape(z.shape[0], -1)
        return ((flat - scale * center) @ mat + scale * center).reshape(z.shape)

    def pred(z, k, txt):
        n = z.shape[0]
        h = torch.cat([hist_n.expand(n, -1, -1), hist_m.expand(n, -1, -1)])
        out = den(torch.cat([z, reflect(z, sqrt_abar[k - 1])]), torch.full((2 * n,), k, dtype=torch.long), h,
                  torch.cat([txt, txt]))  # fmt: skip
        own, other = out[:n], reflect(out[n:], 1.0)
        return own + w * (other - own)

    z0 = sample(model.schedule, pred, noises.shape[1:], text, null, cfg_scale, noises=noises, weights=weights)
    own = vae.decode(hist_n, z0 * vae.latent_std)
    other = vae.decode(hist_m, reflect(z0, 1.0) * vae.latent_std) @ fa + fb
    return own + w * (other - own)

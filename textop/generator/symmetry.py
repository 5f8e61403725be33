"""Mirror-symmetric sampling: a text that names no side must not favour one.

The training data are mirrored, yet the bundled model turned right on texts without a side: at guidance 5
`walk backwards` curved right on 20 seeds of 20 (a median 111 deg in 4 s) and `bow` on 19. Two small
asymmetries add up: the text-conditioned branch is trained with left-side texts masked (``data.canonical_side``),
which guidance multiplies (-5 deg on the first primitive of `walk backwards`), and the VAE decoder is not exactly
mirror-equivariant; the history then carries each primitive's lean into the next one.

For such texts the sampler averages every prediction with its mirror image: the denoiser's (the latent mapped by
``LatentMirror``, the history by the exact feature mirror) and the decoder's. The sampler is then exactly
equivariant (mirrored history and noise give the mirrored primitive), so from a symmetric start a sideless text
turns left and right alike.

Mirroring is not linear in the VAE latent in general; ``fit_latent_mirror`` fits the nearest orthogonal
involution about a centre (so noise maps to noise, and mirroring twice is the identity) to pairs of latents
encoded from the model's own primitives and their mirror images.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import torch

from textop.motion.features import mirror_features

log = logging.getLogger(__name__)

META_KEY = "latent_mirror"


@dataclass(frozen=True)
class LatentMirror:
    """z -> (z - c) M + c for a clean latent (in the denoiser's units, z / latent_std); M symmetric orthogonal."""

    matrix: np.ndarray  # (L, L)
    center: np.ndarray  # (L,)
    fit_r2: float = float("nan")  # share of the mirrored latents' variance the map explains (held-out pairs)

    def to_meta(self) -> dict:
        return {"matrix": self.matrix.tolist(), "center": self.center.tolist(), "fit_r2": self.fit_r2}

    @classmethod
    def from_meta(cls, d: dict) -> LatentMirror:
        return cls(np.asarray(d["matrix"], dtype=np.float64), np.asarray(d["center"], dtype=np.float64),
                   float(d.get("fit_r2", float("nan"))))  # fmt: skip


def latent_mirror(model) -> LatentMirror | None:
    """The model's latent mirror map, or None (a model saved without one, or not in our representation)."""
    d = model.meta.get(META_KEY)
    return LatentMirror.from_meta(d) if d and model.representation.name == "ours" else None


def feature_mirror(model) -> tuple[torch.Tensor, torch.Tensor]:
    """(A, b) with mirror(x) = x A + b for the model's normalised features (``mirror_features`` is a signed
    permutation of the raw features)."""
    dim = model.representation.dim
    a = mirror_features(np.eye(dim))
    std, mean = model.feat_std.double().numpy(), model.feat_mean.double().numpy()
    an = std[:, None] * a / std[None, :]
    bn = (mean @ a - mean) / std
    return torch.from_numpy(an).float(), torch.from_numpy(bn).float()


def _involution(cross: np.ndarray) -> np.ndarray:
    """The symmetric orthogonal matrix nearest the polar factor of a cross-covariance."""
    u, _, vt = np.linalg.svd(cross)
    r = u @ vt
    w, v = np.linalg.eigh((r + r.T) / 2)
    return v @ np.diag(np.where(w >= 0, 1.0, -1.0)) @ v.T


def fit_latent_mirror(model, episodes: int = 300, primitives: int = 12, seed: int = 0, progress: bool = False,
                      text_encoder=None) -> LatentMirror:  # fmt: skip
    """Fit the latent mirror on the model's own primitives: streams of its training texts (a new text every 4
    primitives), each primitive encoded with its history and again mirrored. ~1 min on one core."""
    from tqdm import tqdm

    from textop.generator.stream import StreamingGenerator

    texts = model.meta.get("texts") or ["walk", "stand", "turn left", "wave right hand"]
    gen = StreamingGenerator(model, seed=seed, text_encoder=text_encoder, understand=False, hold_after_s=None)
    vae, rng = model.vae, np.random.default_rng(seed)

    def encode(hist, fut):
        x = model.normalize(torch.from_numpy(np.concatenate([hist, fut]).astype(np.float32))[None])
        return (vae.encode(x)[0] / vae.latent_std)[0].reshape(-1).numpy()

    z, zm = [], []
    with torch.inference_mode():
        for ep in tqdm(range(episodes), desc="latent mirror", disable=not progress):
            gen.reset(seed=seed + ep)
            for i in range(primitives):
                if i % 4 == 0:
                    text = texts[rng.integers(len(texts))]
                hist = gen.history.astype(np.float64)
                fut = gen.step(text).features
                z.append(encode(hist, fut))
                zm.append(encode(mirror_features(hist), mirror_features(fut)))
    z, zm = np.asarray(z, dtype=np.float64), np.asarray(zm, dtype=np.float64)
    n_fit = int(0.8 * len(z))
    x, y = np.r_[z[:n_fit], zm[:n_fit]], np.r_[zm[:n_fit], z[:n_fit]]  # both directions: a symmetric problem
    center = x.mean(0)
    matrix = _involution((x - center).T @ (y - center))
    pred = (z[n_fit:] - center) @ matrix + center
    r2 = 1.0 - ((pred - zm[n_fit:]) ** 2).sum() / ((zm[n_fit:] - zm[:n_fit].mean(0)) ** 2).sum()
    log.info("latent mirror: %d pairs, held-out R^2 %.3f, %d of %d directions flip sign", len(z), r2,
             int((np.linalg.eigvalsh(matrix) < 0).sum()), len(matrix))  # fmt: skip
    return LatentMirror(matrix, center, float(r2))


def add_latent_mirror(model, **kwargs) -> LatentMirror:
    """Fit the model's latent mirror and keep it in ``model.meta`` (saved with the model)."""
    lm = fit_latent_mirror(model, **kwargs)
    model.meta[META_KEY] = lm.to_meta()
    return lm

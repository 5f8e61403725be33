"""A TMR-style text-motion evaluator: contrastive motion and text encoders with a shared latent space.

Motion side: a transformer over the normalised 69-d features of a clip (<= 200 frames at 50 Hz) with a
learned summary token. Text side: the frozen MiniLM sentence embedding through an MLP (TMR runs a
transformer over DistilBERT tokens; a sentence embedding is what ships offline here). Loss: symmetric
InfoNCE at temperature 0.1 where negatives whose texts are near-duplicates (MiniLM cosine > 0.8) are
masked, as TMR does. Embeddings are L2-normalised; metrics use Euclidean distances between them.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from textop.motion.features import FEATURE_DIM, FeatureStats, motion_to_features
from textop.motion.mirror import mirror_motion
from textop.motion.motion import Motion, atomic_write

log = logging.getLogger(__name__)
MAX_FRAMES = 200


@dataclass
class EvaluatorConfig:
    d_model: int = 128
    layers: int = 3
    heads: int = 4
    ffn: int = 256
    latent: int = 128
    dropout: float = 0.1
    text_dim: int = 384
    text_encoder: str = "minilm"
    max_frames: int = MAX_FRAMES
    min_frames: int = 25  # shorter label spans are too ambiguous to retrieve
    patch: int = 4  # frames per token (50 Hz -> 12.5 tokens/s): attention cost drops 16x
    temperature: float = 0.1
    neg_text_threshold: float = 0.8
    batch: int = 64
    lr: float = 3e-4
    steps: int = 3000
    seed: int = 0


def _sinusoid(n: int, d: int) -> torch.Tensor:
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, d, 2, dtype=torch.float32) * (-math.log(10000.0) / d))
    pe = torch.zeros(n, d)
    pe[:, 0::2], pe[:, 1::2] = torch.sin(pos * div), torch.cos(pos * div)
    return pe


class MotionEncoder(nn.Module):
    def __init__(self, cfg: EvaluatorConfig):
        super().__init__()
        self.patch = cfg.patch
        self.inp = nn.Linear(FEATURE_DIM * cfg.patch, cfg.d_model)
        self.token = nn.Parameter(torch.zeros(1, 1, cfg.d_model))
        layer = nn.TransformerEncoderLayer(cfg.d_model, cfg.heads, cfg.ffn, cfg.dropout, activation="gelu",
                                           batch_first=True)  # fmt: skip
        self.encoder = nn.TransformerEncoder(layer, cfg.layers, enable_nested_tensor=False)
        self.out = nn.Linear(cfg.d_model, cfg.latent)
        self.register_buffer("pe", _sinusoid(cfg.max_frames // cfg.patch + 2, cfg.d_model), persistent=False)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """x (B, T, 69) normalised, mask (B, T) True = valid -> (B, latent) unit vectors."""
        b, t, _ = x.shape
        pad = (-t) % self.patch
        if pad:
            x = nn.functional.pad(x, (0, 0, 0, pad))
            mask = nn.functional.pad(mask, (0, pad))
        x = x.reshape(b, -1, self.patch * FEATURE_DIM)  # consecutive frames side by side
        mask = mask.reshape(b, -1, self.patch).any(-1)
        h = torch.cat([self.token.expand(b, -1, -1), self.inp(x)], dim=1) + self.pe[: x.shape[1] + 1]
        pad = torch.cat([torch.zeros(len(x), 1, dtype=torch.bool, device=x.device), ~mask], dim=1)
        h = self.encoder(h, src_key_padding_mask=pad)
        return nn.functional.normalize(self.out(h[:, 0]), dim=-1)


class TextHead(nn.Module):
    def __init__(self, cfg: EvaluatorConfig):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(cfg.text_dim, cfg.d_model * 2), nn.GELU(), nn.Dropout(cfg.dropout),
                                 nn.Linear(cfg.d_model * 2, cfg.latent))  # fmt: skip

    def forward(self, e: torch.Tensor) -> torch.Tensor:
        return nn.functional.normalize(self.net(e), dim=-1)


@dataclass
class PairSet:
    """Text-motion pairs: raw features (list of (T_i, 69)), texts, source clip of each."""

    features: list[np.ndarray] = field(default_factory=list)
    texts: list[str] = field(default_factory=list)
    sources: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.texts)


def make_pairs(motions, max_frames: int = MAX_FRAMES, min_frames: int = 25, mirror: bool = True) -> PairSet:
    """Each label span becomes pairs of <= max_frames (+1 raw frame for the deltas), consecutive chunks."""
    pairs = PairSet()
    for motion in motions:
        for m in [motion, mirror_motion(motion)] if mirror else [motion]:
            for s, e, text in m.labels:
                for a in range(s, e - min_frames, max_frames):
                    b = min(e, a + max_frames + 1)
                    if b - a - 1 < min_frames:
                        continue
                    feats, _ = motion_to_features(m.slice(a, b))
                    pairs.features.append(feats.astype(np.float32))
                    pairs.texts.append(text)
                    pairs.sources.append(motion.source)
    return pairs


def _pad(features: list[np.ndarray], stats: FeatureStats, max_frames: int):
    t = min(max_frames, max(len(f) for f in features))
    x = np.zeros((len(features), t, FEATURE_DIM), dtype=np.float32)
    mask = np.zeros((len(features), t), dtype=bool)
    for i, f in enumerate(features):
        n = min(t, len(f))
        x[i, :n] = stats.normalize(f[:n])
        mask[i, :n] = True
    return torch.from_numpy(x), torch.from_numpy(mask)


class Evaluator:
    """Embeds motions (features or Motion) and texts into the shared space."""

    def __init__(self, config: EvaluatorConfig, stats: FeatureStats):
        self.config, self.stats = config, stats
        torch.manual_seed(config.seed)
        self.motion_encoder = MotionEncoder(config)
        self.text_head = TextHead(config)
        self._text = None

    def text_encoder(self):
        if self._text is None:
            from textop.text import get_encoder

            self._text = get_encoder(self.config.text_encoder)
        return self._text

    def parameters(self):
        return list(self.motion_encoder.parameters()) + list(self.text_head.parameters())

    def train(self, mode: bool = True) -> Evaluator:
        self.motion_encoder.train(mode)
        self.text_head.train(mode)
        return self

    @torch.no_grad()
    def embed_motions(self, motions, batch: int = 64) -> np.ndarray:
        """Motions or raw feature arrays -> (N, latent)."""
        self.train(False)
        feats = [motion_to_features(m)[0] if isinstance(m, Motion) else np.asarray(m, np.float32) for m in motions]
        out = [self.motion_encoder(*_pad(feats[i : i + batch], self.stats, self.config.max_frames))
               for i in range(0, len(feats), batch)]  # fmt: skip
        return torch.cat(out).numpy()

    @torch.no_grad()
    def embed_texts(self, texts) -> np.ndarray:
        self.train(False)
        e = torch.from_numpy(self.text_encoder().encode(list(texts)))
        return self.text_head(e).numpy()

    # ------------------------------------------------------------------ persistence
    def save(self, folder) -> Path:
        folder = Path(folder)
        state = {"motion_encoder": self.motion_encoder.state_dict(), "text_head": self.text_head.state_dict(),
                 "config": asdict(self.config), "mean": self.stats.mean, "std": self.stats.std}  # fmt: skip

        def write(tmp):
            torch.save(state, tmp)

        return atomic_write(folder / "evaluator.pt", write)

    @classmethod
    def load(cls, path=None) -> Evaluator:
        """From a file or folder; None = the small evaluator bundled with textop."""
        path = Path(path) if path is not None else bundled_evaluator_path()
        if path.is_dir():
            path = path / "evaluator.pt"
        if not path.exists():
            raise FileNotFoundError(f"no evaluator at {path}; train one with `textop eval train-evaluator`")
        state = torch.load(path, map_location="cpu", weights_only=False)
        ev = cls(EvaluatorConfig(**state["config"]), FeatureStats(np.asarray(state["mean"]), np.asarray(state["std"])))
        ev.motion_encoder.load_state_dict(state["motion_encoder"])
        ev.text_head.load_state_dict(state["text_head"])
        return ev.train(False)


def bundled_evaluator_path() -> Path:
    from textop.bundled import ASSETS

    return ASSETS / "evaluator" / "evaluator.pt"


def contrastive_loss(m: torch.Tensor, t: torch.Tensor, text_emb: torch.Tensor, temperature: float,
                     threshold: float) -> torch.Tensor:  # fmt: skip
    """Symmetric InfoNCE; pairs whose texts are near-duplicates are not used as negatives."""
    logits = m @ t.T / temperature
    e = nn.functional.normalize(text_emb, dim=-1)
    same = (e @ e.T) > threshold
    same.fill_diagonal_(False)
    logits = logits.masked_fill(same, float("-inf"))
    target = torch.arange(len(m))
    return 0.5 * (nn.functional.cross_entropy(logits, target) + nn.functional.cross_entropy(logits.T, target))


def retrieval(evaluator: Evaluator, pairs: PairSet, seed: int = 0) -> dict:
    """R@1/2/3 (batches of 32) and MM-Dist of real motion vs real text."""
    from textop.eval.metrics import mm_dist, r_precision

    mot = evaluator.embed_motions(pairs.features)
    txt = evaluator.embed_texts(pairs.texts)
    if len(pairs) < 32:
        return {"pairs": len(pairs), "note": "fewer than 32 pairs: no R-precision"}
    r = r_precision(txt, mot, seed=seed)
    shuffled = r_precision(txt[np.random.default_rng(seed).permutation(len(txt))], mot, seed=seed)
    return {"pairs": len(pairs), "R@1": float(r[0]), "R@2": float(r[1]), "R@3": float(r[2]),
            "MM-Dist": mm_dist(txt, mot), "R@3_shuffled_texts": float(shuffled[2])}  # fmt: skip


def train_evaluator(train: PairSet, val: PairSet, config: EvaluatorConfig, out_dir, progress: bool = True) -> dict:
    """Train on ``train`` only; saves the evaluator and a metrics JSON; returns the metrics."""
    from tqdm import tqdm

    if len(train) < 2:
        raise ValueError(f"need at least 2 training pairs, got {len(train)}")
    stats = FeatureStats.compute(np.concatenate(train.features))
    ev = Evaluator(config, stats)
    enc = ev.text_encoder()
    unique = sorted(set(train.texts))
    text_emb = {t: e for t, e in zip(unique, enc.encode(unique), strict=True)}
    params = ev.parameters()
    opt = torch.optim.AdamW(params, lr=config.lr, weight_decay=1e-4)
    rng = np.random.default_rng(config.seed)
    losses = []
    bar = tqdm(range(config.steps), desc="evaluator", disable=not progress)
    for step in bar:
        ev.train(True)
        idx = rng.choice(len(train), min(config.batch, len(train)), replace=False)
        # random crops keep the encoder from keying on clip length alone
        x, mask = _pad([_crop(train.features[i], rng, config.min_frames) for i in idx], stats, config.max_frames)
        e = torch.from_numpy(np.stack([text_emb[train.texts[i]] for i in idx]))
        loss = contrastive_loss(ev.motion_encoder(x, mask), ev.text_head(e), e, config.temperature,
                                config.neg_text_threshold)  # fmt: skip
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(params, 1.0)
        opt.step()
        losses.append(float(loss.detach()))
        if step % 50 == 0:
            bar.set_postfix(loss=f"{np.mean(losses[-50:]):.3f}")
    out_dir = Path(out_dir)
    ev.save(out_dir)
    metrics = {"train": retrieval(ev, train, config.seed), "val": retrieval(ev, val, config.seed),
               "steps": config.steps, "final_loss": float(np.mean(losses[-100:])),
               "train_texts": sorted(set(train.texts)), "config": asdict(config)}  # fmt: skip
    text = json.dumps(metrics, indent=2)
    atomic_write(out_dir / "metrics.json", lambda tmp: Path(tmp).write_text(text))
    curve = np.array(losses)

    def write_curve(tmp):
        with open(tmp, "wb") as f:
            np.save(f, curve)

    atomic_write(out_dir / "loss_curve.npy", write_curve)
    return metrics


def _crop(f: np.ndarray, rng: np.random.Generator, min_frames: int) -> np.ndarray:
    if len(f) <= min_frames or rng.random() < 0.5:
        return f
    n = int(rng.integers(min_frames, len(f) + 1))
    a = int(rng.integers(0, len(f) - n + 1))
    return f[a : a + n]

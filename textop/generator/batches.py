"""The generator's training data side: every text embedded once (with paraphrases and their swap), and batches
of primitive windows with their text indices."""

from __future__ import annotations

import numpy as np
import torch

from textop.data.labels import unstyled
from textop.motion.mirror import needs_mirror
from textop.text.paraphrase import paraphrases


class TextTable:
    """All distinct texts of the corpus (and their paraphrases) embedded once; row 0 is the null ('')
    condition."""

    def __init__(self, texts, embeddings: np.ndarray):
        self.texts = list(texts)
        self.index = {t: i for i, t in enumerate(self.texts)}
        self.emb = torch.as_tensor(embeddings, dtype=torch.float32)
        self.left_only = torch.tensor([needs_mirror(t) for t in self.texts], dtype=torch.bool)
        alts = [[self.index[p] for p in paraphrases(t) if p in self.index] for t in self.texts]
        self.n_alts = torch.tensor([len(a) for a in alts])
        self.alts = torch.zeros(len(alts), max(1, int(self.n_alts.max())), dtype=torch.long)
        for i, a in enumerate(alts):
            self.alts[i, : len(a)] = torch.tensor(a, dtype=torch.long)
        self.content = torch.tensor([self.index.get(unstyled(t) or t, i) for i, t in enumerate(self.texts)])

    @staticmethod
    def wanted(datasets, with_paraphrases: bool, with_unstyled: bool = False) -> list[str]:
        texts = {t for ds in datasets for ts in ds.texts for t in ts if t}
        if with_unstyled:  # content labels trained from every style of their motion
            texts |= {u for t in texts if (u := unstyled(t))}
        if with_paraphrases:  # only then are they trained, and so listed in the model's texts
            texts |= {p for t in texts for p in paraphrases(t)}
        return [""] + sorted(texts)

    @classmethod
    def build(cls, datasets, encoder_name: str, with_paraphrases: bool = False,
              with_unstyled: bool = False) -> TextTable:  # fmt: skip
        from textop.text import get_encoder

        texts = cls.wanted(datasets, with_paraphrases, with_unstyled)
        return cls(texts, get_encoder(encoder_name).encode(texts))

    def extended(self, texts, encoder_name: str) -> TextTable:
        """This table plus the texts it lacks (a resumed run on new data or with paraphrases)."""
        new = [t for t in texts if t not in self.index]
        if not new:
            return self
        from textop.text import get_encoder

        emb = np.concatenate([self.emb.numpy(), get_encoder(encoder_name).encode(new)])
        return TextTable(self.texts + new, emb)

    def lookup(self, texts) -> np.ndarray:
        return np.array([[self.index[t] for t in ts] for ts in texts], dtype=np.int64)

    def keep_well_covered_styles(self, counts: np.ndarray) -> None:
        """Drop styles only into content labels that the styled data outweighs: Bandai's 15 styled walks
        (tired, old, timid...) made `walk`, 785 s of its own data, a slow walk (3 s walks >= 1 m: 6/6 -> 3/6);
        `bow` (3 s own, 47 s styled) is what the swap is for. ``counts``: windows per text index."""
        content = self.content.numpy()
        styled = np.bincount(content, weights=np.where(content != np.arange(len(content)), counts, 0),
                             minlength=len(content))  # fmt: skip
        rich = counts[content] >= styled[content]
        self.content = torch.where(torch.from_numpy(rich), torch.arange(len(content)), self.content)

    def drop_style(self, tidx: torch.Tensor, prob: float, gen: torch.Generator) -> torch.Tensor:
        """Each styled text index swapped, with probability ``prob``, for its content label's."""
        swap = torch.rand(tidx.shape, generator=gen) < prob
        return torch.where(swap, self.content[tidx], tidx)

    def paraphrase(self, tidx: torch.Tensor, prob: float, gen: torch.Generator) -> torch.Tensor:
        """Each text index swapped, with probability ``prob``, for a uniformly drawn paraphrase (if any)."""
        swap = torch.rand(tidx.shape, generator=gen) < prob
        n = self.n_alts[tidx]
        pick = (torch.rand(tidx.shape, generator=gen) * n).long().clamp(max=self.alts.shape[1] - 1)
        return torch.where(swap & (n > 0), self.alts[tidx, pick], tidx)


class Batcher:
    """Random windows (B, window, D) raw + text indices (B, N_prim) from a PrimitiveDataset."""

    def __init__(self, dataset, table: TextTable, text_balance: float = 0.0):
        self.ds = dataset
        self.text_idx = table.lookup(dataset.texts) if len(dataset) else np.zeros((0, 0), np.int64)
        self.weights = None
        if text_balance and len(dataset):
            self.weights = torch.from_numpy(text_balance_weights(self.text_idx, text_balance))

    def get(self, idx: np.ndarray):
        feats = np.stack([self.ds[int(i)]["features"] for i in idx])
        return torch.from_numpy(feats), torch.from_numpy(self.text_idx[idx])

    def sample(self, batch: int, gen: torch.Generator):
        if self.weights is None:
            idx = torch.randint(len(self.ds), (batch,), generator=gen).numpy()
        else:
            idx = torch.multinomial(self.weights, batch, replacement=True, generator=gen).numpy()
        return self.get(idx)


def text_balance_weights(text_idx: np.ndarray, alpha: float) -> np.ndarray:
    """Sampling weight per window: the mean over its primitives of count(text)^-alpha, so rare labels
    (a dozen 'wave left hand' clips) are not drowned by hours of 'walk' (alpha 0: uniform; 1: every
    text equally often)."""
    counts = np.bincount(text_idx.ravel(), minlength=int(text_idx.max()) + 1).astype(np.float64)
    w = (counts[text_idx] ** -alpha).mean(axis=1)
    return w / w.sum()

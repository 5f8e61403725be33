"""What a typed command was understood as: the nearest text the generator was trained on, by cosine similarity
in the text encoder's space, and whether that is close enough to act on.

Below ``threshold`` a command is refused ("not understood; closest known: ...") and the robot keeps doing what
it did, instead of acting on a text the model never learnt. The default threshold comes from the vocabulary
benchmark (``bench/generator.py --vocabulary bench/vocabulary.tsv``; its trade-off table is in the generator's
model card).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_THRESHOLD = 0.6


@dataclass(frozen=True)
class Understanding:
    text: str  # as typed (normalised)
    known: str  # the closest training text
    similarity: float  # cosine similarity of the two embeddings
    understood: bool  # similarity >= the threshold

    def describe(self) -> str:
        if self.text == self.known:
            return f"{self.text!r} (a trained text)"
        return f"{self.text!r} understood as {self.known!r} (similarity {self.similarity:.2f})"


class Vocabulary:
    """The texts a model knows, embedded once; ``understand(text)`` finds the nearest."""

    def __init__(self, encoder, texts, threshold: float = DEFAULT_THRESHOLD):
        self.texts = list(dict.fromkeys(t for t in texts if t))
        if not self.texts:
            raise ValueError("a vocabulary needs at least one known text")
        self.encoder, self.threshold = encoder, float(threshold)
        self._emb = self._unit(encoder.encode(self.texts))

    @staticmethod
    def _unit(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)

    def similarities(self, text: str) -> np.ndarray:
        return self._emb @ self._unit(self.encoder.encode([text]))[0]

    def understand(self, text: str, threshold: float | None = None) -> Understanding:
        """The nearest known text; ``threshold`` (default: the vocabulary's) decides ``understood``."""
        sims = self.similarities(text)
        i = int(np.argmax(sims))
        sim = 1.0 if self.texts[i] == text else float(sims[i])
        return Understanding(text, self.texts[i], sim, sim >= (self.threshold if threshold is None else threshold))

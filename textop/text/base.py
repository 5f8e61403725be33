"""Encoder interface, the per-text cache and the name -> encoder registry."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence

import numpy as np

from textop.errors import TextopError


class TextEncoderError(TextopError, RuntimeError):
    """An encoder that cannot be loaded (missing package or weights); the message says how to fix it."""


class TextEncoder:
    """Subclasses implement ``_embed(list[str]) -> (N, dim)`` for non-empty texts; this adds the cache.

    Texts are stripped; '' (after stripping) gives the zero vector without calling the model, so the
    null condition is exactly zero whatever the encoder. The cache is an LRU of ``cache_size`` texts:
    the runtime re-sends the same command text every primitive, so a hit must be ~free.
    """

    name = "base"
    dim = 0

    def __init__(self, cache_size: int = 4096):
        self.cache_size = cache_size
        self._cache: OrderedDict[str, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()
        self.model_calls = 0  # how many batches reached the model (for tests and stats)

    def _embed(self, texts: list[str]) -> np.ndarray:
        raise NotImplementedError

    def encode(self, texts: Sequence[str] | str) -> np.ndarray:
        if isinstance(texts, str):
            texts = [texts]
        clean = []
        for t in texts:
            if not isinstance(t, str):
                raise TypeError(f"texts must be strings, got {type(t).__name__}: {t!r}")
            clean.append(" ".join(t.split()))
        out = np.zeros((len(clean), self.dim), dtype=np.float32)
        with self._lock:
            missing = sorted({t for t in clean if t and t not in self._cache})
            if missing:
                emb = np.asarray(self._embed(missing), dtype=np.float32)
                if emb.shape != (len(missing), self.dim):
                    raise RuntimeError(f"{self.name}: expected ({len(missing)}, {self.dim}), got {emb.shape}")
                self.model_calls += 1
                for t, e in zip(missing, emb, strict=True):
                    self._cache[t] = e
            for i, t in enumerate(clean):
                if t:
                    out[i] = self._cache[t]
                    self._cache.move_to_end(t)
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return out

    def cache_info(self) -> dict:
        return {"entries": len(self._cache), "model_calls": self.model_calls}


_FACTORIES: dict[str, Callable[..., TextEncoder]] = {}
_INSTANCES: dict[str, TextEncoder] = {}
_LOCK = threading.Lock()


def register_encoder(name: str, factory: Callable[..., TextEncoder]) -> None:
    _FACTORIES[name] = factory


def _builtin() -> None:
    if "minilm" not in _FACTORIES:
        from textop.text.clip import ClipEncoder
        from textop.text.minilm import MiniLMEncoder

        register_encoder("minilm", MiniLMEncoder)
        register_encoder("minilm-torch", MiniLMEncoder)
        # ONNX Runtime on one thread: a new command's text in 1.8 ms (torch: 4.4-5.8 ms), the same embeddings to
        # < 1e-5 (tests/text/test_text.py). What the runtime embeds commands with (fast_encoder); training keeps
        # torch: a torchrun rank holding an ONNX Runtime session aborted at exit in 1 of 4 DDP runs.
        register_encoder("minilm-onnx", lambda **kw: MiniLMEncoder(**{"backend": "onnx", "threads": 1, **kw}))
        register_encoder("clip", ClipEncoder)


def get_encoder(name: str = "minilm", **kwargs) -> TextEncoder:
    """Process-wide encoder instance by name ('minilm' = 'minilm-torch', 'minilm-onnx', 'clip'); kwargs only on
    first use."""
    _builtin()
    with _LOCK:
        if name not in _INSTANCES or kwargs:
            if name not in _FACTORIES:
                raise TextEncoderError(f"unknown text encoder {name!r}; known: {', '.join(sorted(_FACTORIES))}")
            enc = _FACTORIES[name](**kwargs)
            if kwargs:
                return enc
            _INSTANCES[name] = enc
        return _INSTANCES[name]


def fast_encoder(name: str) -> TextEncoder:
    """The encoder ``name`` as the runtime runs it, where each new command waits for it: MiniLM on ONNX Runtime."""
    return get_encoder("minilm-onnx" if name == "minilm" else name)

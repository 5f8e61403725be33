"""Where the models that ship inside the package live (``textop/assets``), and where what is built from them on
first use is kept (the cache), in one place."""

from __future__ import annotations

import os
from pathlib import Path

ASSETS = Path(__file__).resolve().parent / "assets"


def bundled_policy_path() -> Path:
    """The bundled tracker policy (it may be absent: callers say what to do then)."""
    return ASSETS / "tracker" / "policy.onnx"


def cache_dir() -> Path:
    """Files built on first use and reused after (ONNX exports, text embeddings): $TEXTOP_CACHE, else
    ~/.cache/textop."""
    return Path(os.environ.get("TEXTOP_CACHE") or Path.home() / ".cache" / "textop")

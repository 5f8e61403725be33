"""Where the models that ship inside the package live (``textop/assets``), in one place."""

from __future__ import annotations

from pathlib import Path

ASSETS = Path(__file__).resolve().parent / "assets"


def bundled_policy_path() -> Path:
    """The bundled tracker policy (it may be absent: callers say what to do then)."""
    return ASSETS / "tracker" / "policy.onnx"

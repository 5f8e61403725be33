"""CLIP ViT-B/32 text tower (512-d, not normalised, as TextOp) through open_clip, from LOCAL weights only.

No PyPI wheel ships CLIP weights and this project never downloads at run time, so the user points
``TEXTOP_CLIP_WEIGHTS`` (or ``weights=``) at an open_clip / OpenAI ViT-B-32 checkpoint file.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from textop.text.base import TextEncoder, TextEncoderError


class ClipEncoder(TextEncoder):
    name = "clip"
    dim = 512

    def __init__(self, weights: str | os.PathLike | None = None, arch: str = "ViT-B-32", cache_size: int = 4096):
        super().__init__(cache_size)
        weights = weights or os.environ.get("TEXTOP_CLIP_WEIGHTS")
        if not weights:
            raise TextEncoderError(
                "the CLIP encoder needs local weights: set TEXTOP_CLIP_WEIGHTS=/path/to/ViT-B-32.pt "
                "(an open_clip or OpenAI checkpoint); nothing is downloaded"
            )
        path = Path(weights)
        if not path.is_file():
            raise TextEncoderError(f"CLIP weights not found: {path}")
        try:
            import open_clip
        except ImportError:
            raise TextEncoderError(
                "the CLIP encoder needs open_clip: pip install 'textop[clip]' (open_clip_torch)"
            ) from None
        model, _, _ = open_clip.create_model_and_transforms(arch, pretrained=str(path))
        self._model = model.eval()
        self._tokenizer = open_clip.get_tokenizer(arch)

    def _embed(self, texts: list[str]) -> np.ndarray:
        import torch

        with torch.inference_mode():
            return self._model.encode_text(self._tokenizer(texts)).float().numpy()

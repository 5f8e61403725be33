"""Text encoders behind one interface: ``encode(list[str]) -> (N, D) float32``, cached.

The empty string is the null condition of classifier-free guidance and always maps to zeros.
Default: the offline MiniLM sentence encoder (384-d); CLIP ViT-B/32 (512-d, as the paper) from
local open_clip weights.
"""

from textop.text.base import TextEncoder, TextEncoderError, get_encoder, register_encoder

__all__ = ["TextEncoder", "TextEncoderError", "get_encoder", "register_encoder", "encode"]


def encode(texts, name: str = "minilm"):
    """Embed ``texts`` with the named (cached, process-wide) encoder."""
    return get_encoder(name).encode(texts)

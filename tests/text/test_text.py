import numpy as np
import pytest
import torch

from textop.text import TextEncoderError, get_encoder
from textop.text.base import TextEncoder

torch.set_num_threads(1)


class CountingEncoder(TextEncoder):
    name, dim = "count", 3

    def _embed(self, texts):
        return np.array([[len(t), t.count("a"), 1.0] for t in texts])


def test_cache_and_null_embedding():
    enc = CountingEncoder(cache_size=2)
    out = enc.encode(["walk", "", "  walk ", "run"])
    assert out.shape == (4, 3) and out.dtype == np.float32
    np.testing.assert_array_equal(out[1], 0.0)  # null condition is exactly zero
    np.testing.assert_array_equal(out[0], out[2])  # whitespace-normalised
    assert enc.model_calls == 1
    enc.encode(["walk", "run", ""])
    assert enc.model_calls == 1  # all cached
    enc.encode(["jump"])  # evicts the least recently used (walk)
    assert enc.cache_info()["entries"] == 2
    enc.encode(["walk"])
    assert enc.model_calls == 3


def test_bad_input_types():
    with pytest.raises(TypeError):
        CountingEncoder().encode(["ok", 3])


@pytest.fixture(scope="module")
def minilm():
    try:
        return get_encoder("minilm")
    except TextEncoderError as e:
        pytest.skip(str(e))


def test_minilm_embeddings(minilm):
    e = minilm.encode(["walk", "walk forward", "wave left hand", ""])
    assert e.shape == (4, 384)
    np.testing.assert_allclose(np.linalg.norm(e[:3], axis=1), 1.0, atol=1e-5)
    np.testing.assert_array_equal(e[3], 0.0)
    assert e[0] @ e[1] > e[0] @ e[2]  # meaning, not noise
    again = minilm.encode(["wave left hand"])[0]
    np.testing.assert_array_equal(again, e[2])


def test_minilm_onnx_matches_torch(minilm, tmp_path, monkeypatch):
    from textop.text.minilm import MiniLMEncoder

    monkeypatch.setenv("TEXTOP_CACHE", str(tmp_path))
    onnx = MiniLMEncoder(backend="onnx", threads=1)
    texts = ["a person walks forward slowly", "jump", "turn around and sit down on the floor"]
    np.testing.assert_allclose(onnx.encode(texts), minilm.encode(texts), atol=1e-4)


def test_clip_needs_local_weights(monkeypatch, tmp_path):
    monkeypatch.delenv("TEXTOP_CLIP_WEIGHTS", raising=False)
    with pytest.raises(TextEncoderError, match="local weights"):
        get_encoder("clip", weights=None)
    with pytest.raises(TextEncoderError, match="not found"):
        get_encoder("clip", weights=tmp_path / "missing.pt")


def test_unknown_encoder():
    with pytest.raises(TextEncoderError, match="unknown text encoder"):
        get_encoder("nope")

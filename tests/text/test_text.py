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
    """The installed MiniLM (scripts/setup installs its wheel): missing, it is a failure, not a skip."""
    return get_encoder("minilm")


def test_minilm_embeddings(minilm):
    e = minilm.encode(["walk", "walk forward", "wave left hand", ""])
    assert e.shape == (4, 384)
    np.testing.assert_allclose(np.linalg.norm(e[:3], axis=1), 1.0, atol=1e-5)
    np.testing.assert_array_equal(e[3], 0.0)
    assert e[0] @ e[1] > e[0] @ e[2]  # meaning, not noise
    again = minilm.encode(["wave left hand"])[0]
    np.testing.assert_array_equal(again, e[2])


def test_minilm_onnx_matches_torch(tmp_path, monkeypatch):
    """The runtime's ONNX path (the default 'minilm') against the torch forward, one text at a time as commands
    arrive, on every phrasing of both robot-benchmark vocabularies: the same embeddings to 1e-5."""
    from pathlib import Path

    from textop.eval.behaviour import read_vocabulary
    from textop.text.minilm import MiniLMEncoder

    monkeypatch.setenv("TEXTOP_CACHE", str(tmp_path))
    onnx = MiniLMEncoder(backend="onnx", threads=1)
    torch_ = MiniLMEncoder(backend="torch")
    bench = Path(__file__).resolve().parents[2] / "bench"
    texts = ["a person walks forward slowly", "jump", "turn around and sit down on the floor"] + [
        p for f in ("vocabulary.tsv", "vocabulary_heldout.tsv") for _, p in read_vocabulary(bench / f)]
    assert len(texts) > 250
    fast = np.concatenate([onnx.encode([t]) for t in texts])
    np.testing.assert_allclose(fast, torch_.encode(texts), atol=1e-5)
    from textop.runtime.app import RunOptions
    from textop.runtime.assemble import load_generator

    assert load_generator(RunOptions()).text_encoder.backend == "onnx"  # the runtime's commands take the fast path


def test_clip_needs_local_weights(monkeypatch, tmp_path):
    monkeypatch.delenv("TEXTOP_CLIP_WEIGHTS", raising=False)
    with pytest.raises(TextEncoderError, match="local weights"):
        get_encoder("clip", weights=None)
    with pytest.raises(TextEncoderError, match="not found"):
        get_encoder("clip", weights=tmp_path / "missing.pt")


def test_unknown_encoder():
    with pytest.raises(TextEncoderError, match="unknown text encoder"):
        get_encoder("nope")


def test_the_fast_encoder_understands_every_benchmark_phrasing_alike():
    """The bundled generator's vocabulary with the ONNX encoder and with the torch one: the same training text,
    the same verdict, similarities within 1e-5, on every phrasing of both robot-benchmark files."""
    from pathlib import Path

    from textop.eval.behaviour import read_vocabulary
    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.stream import model_vocabulary
    from textop.text.minilm import MiniLMEncoder

    model = MotionGenerator.load(bundled_model_path())
    fast, slow = model_vocabulary(model, get_encoder("minilm-onnx")), model_vocabulary(model, MiniLMEncoder("torch"))
    bench = Path(__file__).resolve().parents[2] / "bench"
    for f in ("vocabulary.tsv", "vocabulary_heldout.tsv"):
        for _, phrase in read_vocabulary(bench / f):
            a, b = fast.understand(phrase), slow.understand(phrase)
            assert (a.known, a.understood, a.unsupported) == (b.known, b.understood, b.unsupported), phrase
            assert abs(a.similarity - b.similarity) < 1e-5, phrase

"""Mirror-symmetric sampling: exact equivariance, its ONNX graph, where the stream uses it."""

import numpy as np
import pytest
import torch

from textop.generator.config import cpu_config
from textop.generator.model import MotionGenerator
from textop.generator.stream import StreamingGenerator, sample_future
from textop.generator.symmetry import LatentMirror, add_latent_mirror, feature_mirror, latent_mirror
from textop.motion.features import mirror_features

from .test_stream import HashEncoder


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    m = MotionGenerator(cpu_config()).eval()
    rng = np.random.default_rng(0)
    m.feat_mean.copy_(torch.from_numpy(rng.normal(0, 0.3, 69)).float())  # statistics that are not mirror-invariant
    m.feat_std.copy_(torch.from_numpy(rng.uniform(0.5, 2.0, 69)).float())
    add_latent_mirror(m, episodes=24, text_encoder=HashEncoder())
    return m


def _inputs(model, seed=0):
    g = torch.Generator().manual_seed(seed)
    hist = torch.randn(1, 2, 69, generator=g)
    text = torch.randn(1, 384, generator=g)
    noises = torch.randn(model.schedule.steps, 1, 1, 48, generator=g)
    return hist, text, noises


def _mirrored_noises(model, noises):
    """The noise of the mirrored chain: z_K through the latent mirror at its noise level, step noises rotated."""
    lm = latent_mirror(model)
    mat, c = torch.from_numpy(lm.matrix).float(), torch.from_numpy(lm.center).float()
    s = model.schedule.alpha_bars.sqrt().float()[-1]
    out = noises.reshape(len(noises), -1) @ mat
    out[0] = (noises[0].reshape(-1) - s * c) @ mat + s * c
    return out.reshape(noises.shape)


def test_feature_mirror_is_mirror_features_in_normalised_units(model):
    a, b = feature_mirror(model)
    x = torch.randn(5, 69)
    want = model.normalize(torch.from_numpy(mirror_features(model.denormalize(x).double().numpy())).float())
    torch.testing.assert_close(x @ a + b, want, atol=1e-5, rtol=1e-5)


def test_latent_mirror_is_an_orthogonal_involution_kept_in_the_model_file(model, tmp_path):
    lm = latent_mirror(model)
    np.testing.assert_allclose(lm.matrix, lm.matrix.T, atol=1e-9)
    np.testing.assert_allclose(lm.matrix @ lm.matrix, np.eye(48), atol=1e-9)
    z = np.random.default_rng(1).normal(size=(3, 48))
    np.testing.assert_allclose((((z - lm.center) @ lm.matrix + lm.center) - lm.center) @ lm.matrix + lm.center, z,
                               atol=1e-9)  # fmt: skip
    model.save(tmp_path / "m.pt")
    again = latent_mirror(MotionGenerator.load(tmp_path / "m.pt"))
    np.testing.assert_array_equal(again.matrix, lm.matrix)
    assert isinstance(again, LatentMirror) and np.isfinite(again.fit_r2)


@torch.inference_mode()
def test_symmetric_sampling_is_exactly_mirror_equivariant(model):
    """Mirrored history and noise give the mirrored primitive with mirror=1; the plain sampler does not."""
    hist, text, noises = _inputs(model)
    a, b = feature_mirror(model)
    nm = _mirrored_noises(model, noises)
    errors = {}
    for w in (0.0, 1.0):
        own = sample_future(model, hist, text, noises, 5.0, w)
        other = sample_future(model, hist @ a + b, text, nm, 5.0, w) @ a + b
        errors[w] = float((own - other).abs().max())
    assert errors[1.0] < 1e-4
    assert errors[0.0] > 1e-2, "an untrained model should not be equivariant by itself"


def test_onnx_mirror_graph_matches_torch(model, tmp_path):
    from textop.generator.export import OnnxSampler, export_sampler

    hist, text, noises = _inputs(model, seed=2)
    sampler = OnnxSampler(model, export_sampler(model, tmp_path / "m.onnx", mirror=True))
    for w in (0.0, 1.0):
        with torch.inference_mode():
            want = sample_future(model, hist, text, noises, 5.0, w).numpy()
        np.testing.assert_allclose(sampler.run(hist.numpy(), text.numpy(), noises.numpy(), 5.0, w), want, atol=1e-4)
    plain = OnnxSampler(model, export_sampler(model, tmp_path / "p.onnx"))
    with pytest.raises(ValueError, match="without the mirror input"):
        plain.run(hist.numpy(), text.numpy(), noises.numpy(), 5.0, 1.0)


def test_stream_mirrors_only_texts_without_a_side(model, monkeypatch):
    g = StreamingGenerator(model, text_encoder=HashEncoder(), symmetric=True, understand=False)
    calls = []
    real = StreamingGenerator.sample_features

    def spy(self, hist, emb, noises, mirror=0.0, *rest):
        calls.append(mirror)
        return real(self, hist, emb, noises, mirror, *rest)

    monkeypatch.setattr(StreamingGenerator, "sample_features", spy)
    for text in ("walk backwards", "wave right hand", "wave left hand", "bow"):
        g.step(text)
    assert calls == [1.0, 0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="latent mirror"):
        StreamingGenerator(MotionGenerator(cpu_config()), text_encoder=HashEncoder(), symmetric=True)

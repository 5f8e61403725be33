from dataclasses import replace

import pytest
import torch

from textop.generator.config import GeneratorConfig, TransformerConfig, cpu_config, get_preset, paper_config
from textop.generator.model import GeneratorFileError, MotionGenerator
from textop.generator.models import SkipTransformer


def test_paper_preset_is_the_table():
    c = paper_config()
    for net, layers in ((c.vae.net, 9), (c.denoiser.net, 8)):
        assert (net.d_model, net.ff_dim, net.heads, net.layers) == (512, 1024, 4, layers)
    assert c.vae.latent_dim == 128 and c.train.batch_size == 512 and c.train.vae.lr == 1e-4
    assert c.diffusion.steps == 5 and c.diffusion.cfg_scale == 5.0 and c.train.text_dropout == 0.1
    assert (c.data.history, c.data.future, c.data.num_primitives) == (2, 8, 4)
    assert c.train.vae.max_rollout == 1.0 and c.train.ldm.max_rollout == 0.8
    w = c.loss
    assert (w.rec, w.kl, w.simple, w.body_trans, w.body_rot, w.dof, w.dof_vel, w.contact) == (
        1.0, 1e-4, 1.0, 0.05, 0.01, 0.03, 1e-5, 0.01)  # fmt: skip
    assert GeneratorConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="unknown preset"):
        get_preset("huge")
    with pytest.raises(ValueError, match="unknown"):
        GeneratorConfig.from_dict({"bogus": 1})


def test_rollout_curriculum():
    s = cpu_config().train.ldm
    assert s.rollout_prob(0) == 0.0 and s.rollout_prob(s.teacher_steps - 1) == 0.0
    mid = s.rollout_prob(s.teacher_steps + s.ramp_steps // 2)
    assert mid == pytest.approx(s.max_rollout / 2, rel=0.01)
    assert s.rollout_prob(s.steps) == s.max_rollout == 0.8


@pytest.mark.parametrize("preset", ["cpu", "paper"])
def test_shapes(preset):
    c = get_preset(preset)
    m = MotionGenerator(c).eval()
    b = 3
    frames = torch.randn(b, 10, 69)
    mu, logvar = m.vae.encode(frames)
    assert mu.shape == logvar.shape == (b, 1, c.vae.latent_dim)
    fut = m.vae.decode(frames[:, :2], mu)
    assert fut.shape == (b, 8, 69)
    z0 = m.denoiser(torch.randn(b, 1, c.vae.latent_dim), torch.tensor([1, 3, 5]), frames[:, :2], torch.randn(b, 384))
    assert z0.shape == (b, 1, c.vae.latent_dim)
    assert torch.isfinite(z0).all() and torch.isfinite(fut).all()


def test_skip_transformer_layout():
    st = SkipTransformer(TransformerConfig(d_model=16, ff_dim=32, heads=2, layers=5))
    assert len(st.inp) == len(st.out) == len(st.merge) == 2
    with pytest.raises(ValueError, match="odd"):
        SkipTransformer(TransformerConfig(d_model=16, ff_dim=32, heads=2, layers=4))


def test_save_load_roundtrip(tmp_path):
    m = MotionGenerator(cpu_config()).eval()
    m.vae.latent_std.fill_(0.5)
    m.save(tmp_path / "m.pt", meta={"note": "x"})
    m2 = MotionGenerator.load(tmp_path / "m.pt")
    x = torch.randn(2, 10, 69)
    torch.testing.assert_close(m.vae.encode(x)[0], m2.vae.encode(x)[0])
    assert m2.vae.latent_std.item() == 0.5 and m2.meta["note"] == "x"
    (tmp_path / "bad.pt").write_bytes(b"not a model")
    with pytest.raises(GeneratorFileError):
        MotionGenerator.load(tmp_path / "bad.pt")
    with pytest.raises(GeneratorFileError, match="not found"):
        MotionGenerator.load(tmp_path / "none.pt")


def test_text_whitening_separates_close_texts_and_keeps_null_zero(tmp_path):
    import numpy as np

    from textop.generator.models import text_whitening

    rng = np.random.default_rng(0)
    common = rng.standard_normal(16)
    side = np.zeros(16)
    side[3] = 0.2  # a small "left vs right" direction on top of a shared one, as MiniLM's embeddings
    emb = np.stack([common + s * side + 0.05 * rng.standard_normal(16) for s in (1, -1) * 20])
    emb[:, 10:] = 0.0  # the training texts span 10 of 16 dims
    w = text_whitening(emb, eps_rel=1e-3)
    cos = lambda a, b: a @ b / np.linalg.norm(a) / np.linalg.norm(b)  # noqa: E731
    left, right = common + side, common - side
    assert cos(left, right) > 0.95 and cos(left @ w, right @ w) < 0.5
    assert np.linalg.norm(emb @ w, axis=1).mean() == pytest.approx(1.0, rel=1e-5)
    outside = np.zeros(16)
    outside[12] = 1.0
    assert np.allclose(outside @ w, 0.0, atol=1e-6)  # unseen directions are dropped, not amplified

    c = cpu_config()
    c = replace(c, denoiser=replace(c.denoiser, text_whiten=1.0))
    m = MotionGenerator(c).eval()
    m.denoiser.text_whiten.copy_(torch.from_numpy(text_whitening(rng.standard_normal((50, 384)), 1.0)))
    z, k, hist = torch.randn(2, 1, 48), torch.tensor([1, 3]), torch.randn(2, 2, 69)
    null, text = torch.zeros(2, 384), torch.randn(2, 384)
    plain = MotionGenerator(replace(c, denoiser=replace(c.denoiser, text_whiten=0.0))).eval()
    plain.load_state_dict({k_: v for k_, v in m.state_dict().items() if k_ != "denoiser.text_whiten"})
    with torch.no_grad():  # the null condition is unchanged by whitening; a real text is not
        torch.testing.assert_close(m.denoiser(z, k, hist, null), plain.denoiser(z, k, hist, null))
        assert not torch.allclose(m.denoiser(z, k, hist, text), plain.denoiser(z, k, hist, text))
    m.save(tmp_path / "w.pt")
    torch.testing.assert_close(MotionGenerator.load(tmp_path / "w.pt").denoiser.text_whiten, m.denoiser.text_whiten)

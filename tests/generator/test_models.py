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
    with pytest.raises(ValueError, match="unknown generator preset"):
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

import pytest
import torch


@pytest.fixture(scope="session")
def labelled_clips(walking_clip):
    """Three short labelled slices of a long walking clip (walk + stand + unlabelled gap)."""
    clips = []
    for i, start in enumerate((0, 2000, 4000)):
        m = walking_clip.slice(start, start + 900)
        m.labels = [(0, 500, "walk"), (500, 800, "stand")]
        m.source = f"walk_slice_{i}"
        clips.append(m)
    return clips


@pytest.fixture()
def tiny_config():
    from textop.generator.config import TransformerConfig, cpu_config

    c = cpu_config()
    net = TransformerConfig(d_model=32, ff_dim=64, heads=2, layers=3, dropout=0.1)
    c.vae.net, c.vae.latent_dim = net, 16
    c.denoiser.net = TransformerConfig(d_model=32, ff_dim=64, heads=2, layers=2, dropout=0.1)
    c.train.batch_size = 8
    c.train.vae.steps, c.train.vae.teacher_steps, c.train.vae.ramp_steps = 4, 1, 2
    c.train.ldm.steps, c.train.ldm.teacher_steps, c.train.ldm.ramp_steps = 6, 1, 2
    c.train.checkpoint_every, c.train.val_every, c.train.log_every = 2, 3, 1
    c.data.stride = 32
    c.data.val_fraction = 0.34
    return c


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)

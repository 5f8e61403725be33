"""The generator trained and sampled with each motion representation (tiny smoke runs, synthetic data)."""

import json

import numpy as np
import pytest
import torch
from helpers import StableHashEncoder, synthetic_motion

from textop.generator.config import GeneratorConfig, TransformerConfig, cpu_config
from textop.generator.losses import GeometricLoss
from textop.generator.model import MotionGenerator
from textop.generator.stream import StreamingGenerator, rest_history
from textop.generator.train import Trainer, TrainError
from textop.motion.representations import REPRESENTATIONS
from textop.robot import joint_limits
from textop.text.base import register_encoder

NAMES = list(REPRESENTATIONS)


register_encoder("test-hash", StableHashEncoder)


def _clips():
    labels = [(0, 110, "walk"), (110, 200, "stand")]
    return [synthetic_motion(200, seed=i, turn=0.5 + i, labels=labels) for i in range(3)]


def _config(name: str) -> GeneratorConfig:
    c = cpu_config()
    c.text_encoder = "test-hash"
    c.data.representation = name
    c.vae.net, c.vae.latent_dim = TransformerConfig(d_model=32, ff_dim=64, heads=2, layers=3, dropout=0.1), 16
    c.denoiser.net = TransformerConfig(d_model=32, ff_dim=64, heads=2, layers=1, dropout=0.1)
    c.train.batch_size = 4
    c.train.vae.steps, c.train.vae.teacher_steps, c.train.vae.ramp_steps = 3, 1, 1  # the 3rd step rolls out
    c.train.ldm.steps, c.train.ldm.teacher_steps, c.train.ldm.ramp_steps = 1, 0, 0  # rolls out (p = 0.8)
    c.train.checkpoint_every, c.train.val_every, c.train.log_every = 100, 100, 1
    c.data.stride, c.data.val_fraction = 32, 0.34
    return c


def _valid(m, frames):
    lim = joint_limits()
    assert m.num_frames == frames and m.fps == 50.0
    assert np.isfinite(m.root_pos).all() and np.isfinite(m.dof_pos).all()
    np.testing.assert_allclose(np.linalg.norm(m.root_quat, axis=1), 1.0, atol=1e-6)
    assert (m.dof_pos >= lim[:, 0] - 1e-9).all() and (m.dof_pos <= lim[:, 1] + 1e-9).all()
    assert set(np.unique(m.contacts)) <= {0.0, 1.0}


@pytest.mark.parametrize("name", NAMES)
def test_train_then_stream(name, tmp_path):
    """3 VAE steps (teacher forcing, then rolled-out histories) + one LDM step, save, load, stream."""
    torch.set_num_threads(1)
    rep = REPRESENTATIONS[name]
    t = Trainer(_config(name), None, tmp_path / name, motions=_clips())
    assert t.model.vae.frame_in.in_features == rep.dim and t.model.feat_mean.shape == (rep.dim,)
    r = t.run(progress=False)
    assert r.stage == "done"
    rows = [json.loads(line) for line in (tmp_path / name / "metrics.jsonl").read_text().splitlines()]
    train_rows = [row for row in rows if "loss" in row]
    assert len(train_rows) == 4 and train_rows[2]["rollout_p"] == 1.0
    assert all(np.isfinite(row["loss"]) for row in train_rows)
    has_dof = name != "beyondmimic"
    assert all(("dof" in row) == has_dof and "body_trans" in row and "contact" in row for row in train_rows)
    assert json.loads((tmp_path / name / "config.json").read_text())["data"]["representation"] == name

    model = MotionGenerator.load(tmp_path / name / "model.pt")
    assert model.representation is rep and model.meta["rest_history"] is not None
    g = StreamingGenerator(model, seed=1, text_encoder=StableHashEncoder())
    for text in ("walk", "stand"):
        p = g.step(text)
        assert p.features.shape == (8, rep.dim)
        _valid(p.motion, 8)
    assert g.history.shape == (2, rep.dim)
    init = _clips()[0].slice(50, 60)
    g.reset(init)
    first = g.step("walk").motion
    _valid(first, 8)
    if not rep.window_relative:  # the stream continues exactly from the last initial frame
        np.testing.assert_allclose(first.root_pos[0, :2], init.root_pos[-1, :2], atol=1e-6)
    else:  # decoded in the frame of the history: continues within a step's travel
        assert np.linalg.norm(first.root_pos[0, :2] - init.root_pos[-1, :2]) < 0.5


def test_resume_keeps_the_representation(tmp_path):
    c = _config("robotmdm")
    Trainer(c, None, tmp_path / "r", motions=_clips()).run(stop_after=1, progress=False)
    t = Trainer(None, None, tmp_path / "r", motions=_clips(), resume=True)
    assert t.config.data.representation == "robotmdm" and t.model.representation.dim == 66
    with pytest.raises(TrainError, match="not the model or data layout"):
        Trainer(None, None, tmp_path / "r", motions=_clips(), resume=True, overrides=["data.representation=ours"])
    bad = _config("nope")
    with pytest.raises(TrainError, match="unknown motion representation"):
        Trainer(bad, None, tmp_path / "bad", motions=_clips())


def test_old_configs_and_the_bundled_model_mean_ours():
    d = cpu_config().to_dict()
    del d["data"]["representation"]
    assert GeneratorConfig.from_dict(d).data.representation == "ours"
    from textop.generator.model import bundled_model_path

    if bundled_model_path().is_file():
        assert MotionGenerator.load(bundled_model_path()).representation.name == "ours"


@pytest.mark.parametrize("name", NAMES)
def test_geometric_loss_zero_on_identity_and_sees_a_change(name):
    rep = REPRESENTATIONS[name]
    m = synthetic_motion(40, seed=2)
    x = torch.as_tensor(np.stack([rep.encode(m)[:10], rep.encode(m)[20:30]]), dtype=torch.float32)
    x = rep.rebase(x)
    geo = GeometricLoss(cpu_config().loss, representation=name)
    terms = geo(x, x.clone(), 2)
    assert set(terms) == set(geo.terms) and all(float(v) == 0.0 for v in terms.values())
    y = x.clone()
    y[:, 2:, rep.slices["dof" if rep.dof_slice is not None else "body_pos"]] += 0.1
    terms = geo(y, x, 2)
    assert terms["body_trans"] > 0 and float(geo.total(terms)) > 0


def test_ours_geometric_loss_is_the_original():
    """The representation-aware loss gives ours exactly what the 69-d code gave (same ops, same order)."""
    from textop.motion.features import decode
    from textop.robot import TorchFK

    m = synthetic_motion(40, seed=3)
    gt = torch.as_tensor(REPRESENTATIONS["ours"].encode(m)[None, :10], dtype=torch.float32)
    pred = gt.clone()
    pred[:, 2:] += 0.01 * torch.randn(1, 8, 69, generator=torch.Generator().manual_seed(0))
    terms = GeometricLoss(cpu_config().loss)(pred, gt, 2)
    fk = TorchFK()
    zeros = gt.new_zeros(1, 3)
    pp = fk(*decode(pred, zeros, gt.new_zeros(1))[:3], return_matrix=True)[0]
    gp = fk(*decode(gt, zeros, gt.new_zeros(1))[:3], return_matrix=True)[0]
    assert float(terms["body_trans"]) == float(torch.nn.functional.smooth_l1_loss(pp[:, 2:], gp[:, 2:]))


def test_rest_history_is_rebased_for_window_relative(tmp_path):
    from textop.data.primitives import PrimitiveConfig, PrimitiveDataset

    ds = PrimitiveDataset(_clips(), PrimitiveConfig(representation="beyondmimic"))
    rest = np.asarray(rest_history(ds))
    s = REPRESENTATIONS["beyondmimic"].slices
    np.testing.assert_allclose(rest[0, s["root_pos"]][:2], 0.0, atol=1e-6)  # first frame at the origin
    stats = ds.stats()
    assert stats.mean.shape == (187,) and abs(stats.mean[s["root_pos"]][0]) < 1.0  # not clip-start offsets


@pytest.mark.parametrize("name", ["humanml3d", "beyondmimic"])
def test_onnx_matches_torch(name, tmp_path):
    from textop.generator.export import export_sampler

    torch.manual_seed(0)
    c = _config(name)
    model = MotionGenerator(c).eval()
    path = export_sampler(model, tmp_path / "s.onnx")
    enc = StableHashEncoder()
    a = StreamingGenerator(model, seed=5, text_encoder=enc)
    b = StreamingGenerator(model, seed=5, text_encoder=enc, backend="onnx", onnx_path=path)
    fa, fb = a.step("walk").features, b.step("walk").features
    assert fa.shape == (8, REPRESENTATIONS[name].dim)
    np.testing.assert_allclose(fb, fa, atol=1e-4, rtol=0)


def test_cli_train_with_representation(tmp_path):
    from textop.cli.gen import REPRESENTATION_NAMES
    from textop.cli.main import main
    from textop.motion.motion import save_motion

    assert set(REPRESENTATION_NAMES) == set(REPRESENTATIONS)
    data = tmp_path / "data"
    for m in _clips():
        save_motion(m, data / f"{m.source}.npz")
    sets = ["text_encoder=test-hash", "train.batch_size=4", "data.stride=64", "vae.net.d_model=32", "vae.net.ff_dim=64",
            "vae.latent_dim=8", "denoiser.net.d_model=32", "denoiser.net.ff_dim=64", "denoiser.net.layers=1",
            "train.vae.steps=1", "train.ldm.steps=1"]  # fmt: skip
    out = tmp_path / "run"
    args = ["gen", "train", "--data", str(data), "--out", str(out), "--steps", "1", "--representation", "humanml3d"]
    assert main(args + [a for s in sets for a in ("--set", s)]) == 0
    assert json.loads((out / "config.json").read_text())["data"]["representation"] == "humanml3d"
    resume = ["gen", "train", "--out", str(out), "--resume"]
    assert main(resume + ["--representation", "robotmdm"]) == 1  # a run keeps its representation
    assert main(resume) == 0
    assert MotionGenerator.load(out / "model.pt").representation.name == "humanml3d"

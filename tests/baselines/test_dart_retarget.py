"""DART+Retarget baseline: human-skeleton generator + streaming retargeting as a G1 generator, its
training on human clips, the evaluation protocol and the report's --ablation hook."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers import synthetic_motion
from human_helpers import standing_human

from textop.baselines.dart_retarget import DartRetargetGenerator, is_human_model
from textop.generator.config import TransformerConfig, cpu_config
from textop.generator.model import MotionGenerator
from textop.geometry import quat_to_euler
from textop.motion.motion import MotionError
from textop.robot import joint_limits
from textop.text.base import TextEncoder, register_encoder

ENCODER = "hash-test-dart"


class HashEncoder(TextEncoder):
    """Deterministic stand-in with MiniLM's width (keeps these tests free of the real encoder)."""

    name, dim = ENCODER, 384

    def _embed(self, texts):
        return np.stack([np.random.default_rng(sum(map(ord, t))).standard_normal(384) for t in texts])


register_encoder(ENCODER, HashEncoder)


def _tiny_config():
    c = cpu_config()
    c.vae.net = TransformerConfig(d_model=32, ff_dim=64, heads=2, layers=3, dropout=0.1)
    c.vae.latent_dim = 16
    c.denoiser.net = TransformerConfig(d_model=32, ff_dim=64, heads=2, layers=2, dropout=0.1)
    c.data.representation, c.data.mirror = "human_bandai", False
    c.text_encoder = ENCODER
    return c


@pytest.fixture(scope="module")
def human_model():
    """Randomly initialised, normalised on a swaying stand, with a rest pose as training would save."""
    torch.set_num_threads(1)
    torch.manual_seed(0)
    m = MotionGenerator(_tiny_config())
    feats = m.representation.encode(standing_human(60, sway=0.02))
    m.feat_mean.copy_(torch.as_tensor(feats.mean(0)))
    m.feat_std.copy_(torch.as_tensor(np.maximum(feats.std(0), 1e-2)))
    m.meta["rest_history"] = feats[-2:].tolist()
    return m.eval()


def _valid(m):
    lim = joint_limits()
    assert m.num_frames == 8 and m.fps == 50.0
    assert np.isfinite(m.root_pos).all() and np.isfinite(m.dof_pos).all() and np.isfinite(m.root_quat).all()
    np.testing.assert_allclose(np.linalg.norm(m.root_quat, axis=1), 1.0, atol=1e-9)
    assert (m.dof_pos >= lim[:, 0]).all() and (m.dof_pos <= lim[:, 1]).all()


def test_step_gives_valid_g1_motion_at_the_initial_pose(human_model):
    g = DartRetargetGenerator(human_model, seed=0)
    initial = synthetic_motion(10, seed=4).slice(0, 3)  # somewhere at y = 1 m, facing yaw 0.3
    g.reset(initial, seed=1)
    first = g.step("walk")
    _valid(first.motion)
    assert first.features.shape == (8, 249)
    assert np.linalg.norm(first.motion.root_pos[0, :2] - initial.root_pos[-1, :2]) < 0.05
    dyaw = quat_to_euler(first.motion.root_quat[0])[2] - quat_to_euler(initial.root_quat[-1])[2]
    assert abs((dyaw + np.pi) % (2 * np.pi) - np.pi) < 0.1
    assert 0.6 < first.motion.root_pos[0, 2] < 0.9  # a standing G1 pelvis height
    prev = first.motion
    for text in ("wave", "", "walk"):  # the text may change at every step; the motion stays continuous
        p = g.step(text)
        _valid(p.motion)
        assert np.linalg.norm(p.motion.root_pos[0] - prev.root_pos[-1]) < 0.1
        assert float(np.dot(p.motion.root_quat[0], prev.root_quat[-1])) > 0.99
        prev = p.motion
    assert g.frame == 32 and g.future_len == 8


def test_seeded_and_reset_to_origin(human_model):
    a, b = DartRetargetGenerator(human_model, seed=5), DartRetargetGenerator(human_model, seed=5)
    pa, pb = a.step("walk"), b.step("walk")
    np.testing.assert_array_equal(pa.motion.dof_pos, pb.motion.dof_pos)
    assert np.linalg.norm(pa.motion.root_pos[0, :2]) < 0.05  # no initial motion: at the origin
    a.reset(seed=5)
    np.testing.assert_allclose(a.step("walk").motion.dof_pos, pa.motion.dof_pos, atol=1e-12)


def test_bad_models_and_initial_motions_are_refused(human_model):
    g1 = MotionGenerator(cpu_config())
    assert is_human_model(human_model) and not is_human_model(g1)
    with pytest.raises(ValueError, match="G1 representation"):
        DartRetargetGenerator(g1)
    bare = MotionGenerator(_tiny_config())
    with pytest.raises(ValueError, match="rest_history"):
        DartRetargetGenerator(bare)
    g = DartRetargetGenerator(human_model)
    with pytest.raises(MotionError, match=">= 3 frames"):
        g.reset(synthetic_motion(10).slice(0, 2))


def test_generation_protocol_scores_it(human_model):
    from textop.eval.evaluator import Evaluator
    from textop.eval.protocols import evaluate_generation

    val = []
    for s in range(2):
        m = synthetic_motion(140, seed=s)
        m.labels, m.source = [(0, 70, "walk"), (70, 140, "wave")], f"v{s}"
        val.append(m)
    res = evaluate_generation(DartRetargetGenerator(human_model), Evaluator.load(None), val, replications=1,
                              max_segments=4, progress=False)  # fmt: skip
    assert res.counts == {"segments": 4, "transitions": 2}
    assert all(np.isfinite(res.segment[k][0]) for k in ("FID", "Diversity", "MM-Dist"))
    assert all(np.isfinite(res.transition[k][0]) for k in ("FID", "PJ", "AUJ"))


def test_report_loads_a_human_model_as_dart_retarget(human_model, tmp_path):
    from textop.eval.report import ReportConfig, _load_models

    human_path, g1_path = tmp_path / "human.pt", tmp_path / "g1.pt"
    human_model.save(human_path)
    MotionGenerator(cpu_config()).save(g1_path)
    cfg = ReportConfig(out=str(tmp_path / "r"), ablation=[f"DART+Retarget={human_path}", f"Other={g1_path}"])
    models = _load_models(cfg)
    assert isinstance(models["DART+Retarget"], DartRetargetGenerator)
    assert isinstance(models["Other"], MotionGenerator) and isinstance(models["Ours"], MotionGenerator)


def test_training_on_human_clips(tmp_path):
    """Two stages on labelled human clips: no G1 FK terms, and the saved model starts a stream."""
    from textop.baselines.human_data import LabelledHuman
    from textop.generator.train import Trainer

    clips = []
    for i, kw in enumerate(({"walk": 1.0}, {"walk": 0.5, "turn": 0.7}, {"sway": 0.03})):
        h = standing_human(120, **kw)
        clips.append(LabelledHuman(fps=50.0, joint_names=h.joint_names, parents=h.parents, positions=h.positions,
                                   orientations=h.orientations, skeleton="bandai", source=f"bandai/c{i}",
                                   labels=[(0, 60, "walk"), (60, 120, "stand")]))  # fmt: skip
    c = _tiny_config()
    c.train.batch_size, c.data.stride, c.data.val_fraction = 4, 16, 0.34
    c.train.vae.steps, c.train.vae.teacher_steps, c.train.vae.ramp_steps = 3, 1, 1
    c.train.ldm.steps, c.train.ldm.teacher_steps, c.train.ldm.ramp_steps = 3, 1, 1
    c.train.checkpoint_every, c.train.val_every, c.train.log_every = 3, 3, 1
    tr = Trainer(c, None, tmp_path / "run", motions=clips)
    assert tr.geo.terms == ()
    res = tr.run(progress=False)
    assert res.stage == "done" and "body_trans" not in res.last_losses
    model = MotionGenerator.load(tmp_path / "run" / "model.pt")
    assert is_human_model(model) and model.meta["rest_history"] is not None
    _valid(DartRetargetGenerator(model).step("walk").motion)

"""The evaluator on synthetic classes: the paper's sanity relations must hold once it is trained."""

import numpy as np
import pytest
import torch
from helpers import synthetic_motion

from textop.eval.evaluator import Evaluator, EvaluatorConfig, contrastive_loss, make_pairs, retrieval, train_evaluator
from textop.eval.metrics import fid
from textop.motion import Motion


def _class_motion(kind: str, seed: int) -> Motion:
    m = synthetic_motion(260, seed=seed, turn={"walk forward": 0.0, "turn left": 2.0, "stand": 0.0}[kind])
    if kind == "stand":  # still: no root motion, joints barely move
        m = Motion(fps=50, root_pos=np.tile(m.root_pos[:1], (260, 1)), root_quat=np.tile(m.root_quat[:1], (260, 1)),
                   dof_pos=m.dof_pos[:1] + 0.01 * (m.dof_pos - m.dof_pos[:1]), source=m.source)  # fmt: skip
    m.labels = [(0, 260, kind)]
    m.source = f"{kind}-{seed}"
    return m


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    torch.set_num_threads(1)
    kinds = ["walk forward", "turn left", "stand"]
    train = make_pairs([_class_motion(k, s) for k in kinds for s in range(6)], max_frames=60)
    val = make_pairs([_class_motion(k, 100 + s) for k in kinds for s in range(4)], max_frames=60)
    cfg = EvaluatorConfig(d_model=32, layers=1, ffn=64, latent=32, steps=150, batch=32, max_frames=60)
    out = tmp_path_factory.mktemp("evaluator")
    metrics = train_evaluator(train, val, cfg, out, progress=False)
    return Evaluator.load(out), train, val, metrics


def test_pairs_are_label_spans_in_chunks():
    pairs = make_pairs([_class_motion("walk forward", 0)], max_frames=100, min_frames=25)
    assert [len(f) for f in pairs.features] == [100, 100, 59] * 2  # chunks of a 260-frame span, + mirror
    assert set(pairs.texts) == {"walk forward"}


def test_contrastive_loss_masks_duplicate_texts():
    m = torch.nn.functional.normalize(torch.randn(4, 8, generator=torch.Generator().manual_seed(0)), dim=-1)
    m[1] = m[0]  # pairs 0 and 1 share a text and look alike: unmasked, each is the other's hardest negative
    e = torch.eye(4)[[0, 0, 1, 2]]
    masked = contrastive_loss(m, m, e, 0.1, 0.8)
    unmasked = contrastive_loss(m, m, torch.eye(4), 0.1, 0.8)
    assert masked < unmasked


def test_retrieval_and_fid_sanity(trained):
    ev, train, val, metrics = trained
    assert metrics["val"]["R@3"] > 2 * metrics["val"]["R@3_shuffled_texts"]  # real pairs >> shuffled texts
    emb = ev.embed_motions(val.features)
    half_a, half_b = emb[::2], emb[1::2]
    noisy = ev.embed_motions([f + np.random.default_rng(0).normal(0, 0.05, f.shape).astype(np.float32)
                              for f in val.features[1::2]])  # fmt: skip
    assert fid(half_a, half_b) < 0.5 * fid(half_a, noisy)
    again = retrieval(ev, val)
    assert again["R@3"] == metrics["val"]["R@3"]  # reloaded evaluator gives the same numbers


def test_load_missing_evaluator(tmp_path):
    with pytest.raises(FileNotFoundError, match="train one with"):
        Evaluator.load(tmp_path)

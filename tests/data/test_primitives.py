import json

import numpy as np
import pytest
from helpers import synthetic_motion

from textop.data.primitives import (
    PrimitiveConfig,
    PrimitiveDataset,
    build_datasets,
    primitive_text,
    split_by_source,
)
from textop.motion import FeatureStats, MotionError, motion_to_features


def test_window_layout_and_counts():
    cfg = PrimitiveConfig(stride=4, mirror=False)
    assert cfg.window == 34
    m = synthetic_motion(200)
    ds = PrimitiveDataset([m], cfg)
    assert len(ds) == (199 - 34) // 4 + 1
    item = ds[3]
    assert item["features"].shape == (34, 69) and item["features"].dtype == np.float32
    feats, _ = motion_to_features(m)
    assert np.allclose(item["features"], feats[12:46], atol=1e-6)


def test_primitive_text_is_the_label_covering_most_future_frames():
    labels = [(0, 15, "walk"), (15, 60, "wave left hand")]
    assert primitive_text(labels, 10, 18) == "walk"  # 5 of 8 frames
    assert primitive_text(labels, 12, 20) == "wave left hand"  # 5 of 8 frames
    assert primitive_text(labels, 60, 68) == ""
    cfg = PrimitiveConfig(stride=1, mirror=False)
    ds = PrimitiveDataset([synthetic_motion(80, labels=labels)], cfg)
    # sample 0: primitive k future frames [8k+2, 8k+10)
    assert ds.texts[0] == ("walk", "walk", "wave left hand", "wave left hand")  # [10, 18): 5 walk, 3 wave


def test_mirrored_copies_carry_mirrored_text():
    m = synthetic_motion(60, labels=[(0, 60, "wave left hand")])
    ds = PrimitiveDataset([m], PrimitiveConfig(stride=8))
    texts = {t for ts in ds.texts for t in ts}
    assert texts == {"wave left hand", "wave right hand"}
    assert len(ds) == 2 * len(PrimitiveDataset([m], PrimitiveConfig(stride=8, mirror=False)))


def test_canonical_side_keeps_every_window():
    """canonical_side acts in the loss (tests/generator/test_train.py), not on the windows: dropping the
    left-side windows also dropped the sideless primitives beside them, a left/right bias for those."""
    left = synthetic_motion(60, labels=[(0, 30, "wave left hand"), (30, 60, "stand")])
    full = PrimitiveDataset([left], PrimitiveConfig(stride=8))
    ds = PrimitiveDataset([left], PrimitiveConfig(stride=8, canonical_side=True))
    assert ds.texts == full.texts and len(ds) == len(full)
    with pytest.raises(ValueError, match="mirror"):
        PrimitiveDataset([left], PrimitiveConfig(mirror=False, canonical_side=True))


def test_load_motion_folder_follows_linked_folders(tmp_path):
    from textop.data.primitives import load_motion_folder
    from textop.motion.motion import save_motion

    save_motion(synthetic_motion(20), tmp_path / "real" / "a.npz")
    save_motion(synthetic_motion(20), tmp_path / "mix" / "b.npz")
    (tmp_path / "mix" / "linked").symlink_to(tmp_path / "real", target_is_directory=True)
    assert len(load_motion_folder(tmp_path / "mix")) == 2
    from textop.tracker.motion_lib import read_motion_paths  # the tracker's --motions too

    assert len(read_motion_paths(tmp_path / "mix")) == 2


def test_split_by_source_has_no_leak_and_is_deterministic():
    motions = [synthetic_motion(60, seed=i) for i in range(10)] + [synthetic_motion(60, seed=3)]
    train, val = split_by_source(motions, 0.2)
    assert len(val) >= 2 and {m.source for m in train}.isdisjoint({m.source for m in val})
    train2, val2 = split_by_source(list(reversed(motions)), 0.2)
    assert {m.source for m in val2} == {m.source for m in val}


def test_build_datasets_stats_and_summary(tmp_path):
    motions = [synthetic_motion(120, seed=i, labels=[(0, 60, "walk")]) for i in range(5)]
    train, val, stats = build_datasets(motions, PrimitiveConfig(val_fraction=0.2), save_to=tmp_path)
    saved = FeatureStats.load(tmp_path / "feature_stats.npz")
    assert np.array_equal(saved.mean, stats.mean)
    summary = json.loads((tmp_path / "dataset_summary.json").read_text())
    assert summary["train"]["samples"] == len(train) and len(summary["val_sources"]) == 1
    assert len(train) > 0 and len(val) > 0
    assert stats.mean.shape == (69,) and np.all(stats.std > 0)
    s = train.summary()
    assert s["clips"] == 8 and s["sources"] == 4  # 4 train sources, each mirrored
    assert s["label_hours"]["walk"] == pytest.approx(8 * 60 / 50 / 3600)  # mirrored copies count too
    with pytest.raises(MotionError, match="shorter than 35 frames"):
        build_datasets([synthetic_motion(20, seed=i) for i in range(3)])


def test_long_clips_make_samples(walking_clip):
    train = PrimitiveDataset([walking_clip.slice(0, 500)], PrimitiveConfig(stride=8))
    x = np.stack([train[i]["features"] for i in range(len(train))])
    assert np.isfinite(x).all() and np.abs(x[..., 4]).max() < 0.5  # per-frame yaw change is small

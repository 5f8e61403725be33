"""Human training clips of the DART+Retarget baseline: 50-Hz resampling grid, split, the real corpus."""

from __future__ import annotations

import hashlib
from types import SimpleNamespace

import numpy as np
import pytest
from human_helpers import standing_human

from textop.baselines.human_data import (
    features_to_human,
    load_bandai_clips,
    matching_val_fraction,
    resample_human,
)
from textop.data.primitives import split_by_source
from textop.motion.motion import MotionError


def test_resample_uses_the_retargeter_grid():
    h50 = standing_human(91, walk=1.0, turn=1.0)
    h30 = resample_human(h50, 30.0)  # 90 frames at 50 Hz = 1.8 s -> 55 frames at 30 fps
    assert h30.num_frames == 55
    back = resample_human(h30, 50.0)
    assert back.num_frames == 91  # floor(54 / 30 * 50) + 1
    np.testing.assert_allclose(back.positions[::5], h50.positions[::5], atol=1e-9)  # common instants
    np.testing.assert_allclose(np.linalg.norm(back.orientations, axis=-1), 1.0, atol=1e-9)
    assert np.abs(back.positions - h50.positions).max() < 0.01  # walking at 1 m/s, turning at 1 rad/s


def test_features_to_human_round_trip():
    from textop.motion.representations import get_representation

    rep = get_representation("human_bandai")
    h = standing_human(20, walk=0.8, turn=0.3)
    out = features_to_human(rep, rep.encode(h), h.positions[0, 0], rep.heading(h.orientations[0, 0]))
    assert out.skeleton == "bandai" and out.num_frames == 19
    np.testing.assert_allclose(out.positions, h.positions[:-1], atol=1e-9)


def test_val_fraction_reproduces_the_g1_split():
    names = [f"bandai/clip{i}.bvh.gz" for i in range(40)] + [f"cmu/{i}" for i in range(15)]
    g1 = [SimpleNamespace(source=s) for s in names]
    val = {m.source for m in split_by_source(g1, 0.1)[1]}
    human = [SimpleNamespace(source=m.source) for m in g1 if m.source.startswith("bandai/")]
    f = matching_val_fraction(human, val)
    got = {m.source for m in split_by_source(human, f)[1]}
    assert got == {s for s in val if s.startswith("bandai/")}
    assert matching_val_fraction(human[:1], set()) == 0.0
    last = max((m.source for m in human), key=lambda s: hashlib.sha1(s.encode()).hexdigest())
    with pytest.raises(MotionError, match="cannot reproduce"):  # not a prefix of the hash order
        matching_val_fraction(human, {last})


def test_corpus_clips_match_their_g1_clips(tmp_path):
    """A corpus built from constructed Bandai-named BVHs (tests/human_helpers.py): each human clip is its G1 clip's
    source, same frames, labels and name, and a second load comes from the cache."""
    from human_helpers import bandai_bvh

    from textop.data.corpus import BuildConfig, build_corpus
    from textop.motion.motion import load_motion

    bandai = tmp_path / "src" / "human_bvh_bandai_namco" / "dataset-2"
    bandai.mkdir(parents=True)
    bandai_bvh(bandai / "dataset-2_wave-left-hand_normal_002.bvh.gz", frames=160, raise_arm="left")
    bandai_bvh(bandai / "dataset-2_walk_normal_002.bvh.gz", frames=200, walk=0.6)
    corpus = tmp_path / "corpus"
    build_corpus(tmp_path / "src", corpus, BuildConfig(mirror=False), progress=False)
    clips = load_bandai_clips(corpus, cache=tmp_path / "cache", limit=2)
    again = load_bandai_clips(corpus, cache=tmp_path / "cache", limit=2)  # from the cache
    assert len(clips) == 2
    for c, d in zip(clips, again, strict=True):
        g1 = load_motion(next((corpus / "clips").rglob(f"{c.meta['name']}.npz")))
        assert c.num_frames == g1.num_frames and c.labels == g1.labels and c.source == g1.source
        assert c.fps == 50.0 and len(c.joint_names) == 21
        np.testing.assert_allclose(d.positions, c.positions, atol=1e-5)

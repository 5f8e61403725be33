"""Adaptive start sampling and the paper's tracking metrics on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from textop.tracker import metrics as M
from textop.tracker.motion_lib import AdaptiveSampler


def test_bins_and_adaptive_weighting(library):
    s = AdaptiveSampler(library, "adaptive", bin_s=1.0, ema=0.5, uniform_ratio=0.1)
    # clip 0: 120 frames -> bins at 0, 50, 100; clip 1: 60 frames -> bins at 0, 50
    np.testing.assert_array_equal(s.bin_clip, [0, 0, 0, 1, 1])
    np.testing.assert_array_equal(s.bin_start, [0, 50, 100, 0, 50])
    np.testing.assert_allclose(s.probabilities(), 0.2)
    s.record(np.array([0, 0]), np.array([60, 75]))  # two failures in clip 0's second bin
    s.update()
    p = s.probabilities()
    assert p[1] == p.max() and p[1] > 0.9
    clip, frame = s.sample(2000, np.random.default_rng(0))
    assert np.mean((clip == 0) & (frame >= 50) & (frame < 100)) > 0.85
    assert np.all(frame < library.clip_length[clip])
    assert s.bin_of(np.array([1]), np.array([59]))[0] == 4


def test_start_and_uniform_modes(library):
    rng = np.random.default_rng(0)
    clip, frame = AdaptiveSampler(library, "start").sample(50, rng)
    assert np.all(frame == 0) and set(clip) == {0, 1}
    with pytest.raises(ValueError):
        AdaptiveSampler(library, "bogus")


def _two_link(T=4):
    ref = np.zeros((T, 2, 3))
    ref[:, 1, 2] = 1.0  # link 1 one metre above the root
    return ref


def test_metrics_hand_computed():
    ref = _two_link()
    pol = ref.copy()
    pol[:, :, 0] += 0.1  # whole body shifted 10 cm: global error only
    assert M.g_mpjpe(pol, ref) == pytest.approx(100.0)
    assert M.mpjpe(pol, ref) == pytest.approx(0.0)
    assert M.max_root_relative_error(pol, ref) == pytest.approx(0.0)
    pol2 = ref.copy()
    pol2[2, 1, 0] = 0.4  # link 1 off by 0.4 m at frame 2 only
    # root-relative mean over links at frame 2 = (0 + 0.4) / 2 = 0.2 -> success at 0.3 m
    assert M.max_root_relative_error(pol2, ref) == pytest.approx(0.2)
    assert M.mpjpe(pol2, ref) == pytest.approx(1000 * 0.4 / 8)
    # v: diffs of link 1 x: [0, 0.4, -0.4] -> per (t, link) norms over 3 x 2 entries
    assert M.e_vel(pol2, ref) == pytest.approx(1000 * 0.8 / 6)
    # a: [0.4, -0.8] -> 1.2 over 2 x 2 entries
    assert M.e_acc(pol2, ref) == pytest.approx(1000 * 1.2 / 4)
    c = M.clip_metrics(pol2, ref)
    assert c["success"] and not c["fell"]
    pol3 = ref.copy()
    pol3[1, 1, 1] = 0.7
    assert not M.clip_metrics(pol3, ref)["success"]  # 0.35 m > 0.3 m
    assert not M.clip_metrics(pol2, ref, fell=True)["success"]


def test_summary_and_bad_input():
    ref = _two_link()
    a = M.clip_metrics(ref, ref)
    b = M.clip_metrics(ref + [0.2, 0, 0], ref, fell=True)
    s = M.summarize([a, b])
    assert s["succ"] == 0.5 and s["falls"] == 1
    assert s["g_mpjpe"] == pytest.approx(100.0)
    with pytest.raises(ValueError):
        M.g_mpjpe(np.zeros((3, 2, 3)), np.zeros((3, 3, 3)))

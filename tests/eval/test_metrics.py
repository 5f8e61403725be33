import numpy as np
import pytest

from textop.eval.metrics import (
    area_under_jerk,
    dataset_jerk_level,
    diversity,
    fid,
    jerk_curve,
    mean_ci,
    mm_dist,
    peak_jerk,
    r_precision,
)  # fmt: skip

rng = np.random.default_rng(0)


def test_fid_closed_forms():
    x = rng.normal(size=(4000, 3))
    assert fid(x, x) == pytest.approx(0, abs=1e-8)
    # Same covariance, shifted mean: FID = |mu_x - mu_y|^2.
    assert fid(x, x + [1.0, 2.0, 0.0]) == pytest.approx(5.0, abs=1e-6)
    # Diagonal covariances: FID = sum (sigma_x - sigma_y)^2 (+ mean term).
    a = rng.normal(size=(20000, 2)) * [1.0, 2.0]
    b = rng.normal(size=(20000, 2)) * [3.0, 2.0]
    assert fid(a, b) == pytest.approx(4.0, rel=0.05)
    with pytest.raises(ValueError, match="same D"):
        fid(x, x[:, :2])


def test_fid_separates_halves_from_noise():
    real = rng.normal(size=(600, 16))
    half_a, half_b = real[:300], real[300:]
    assert fid(half_a, half_b) * 10 < fid(half_a, half_b + 2 * rng.normal(size=half_b.shape))


def test_diversity():
    assert diversity(np.ones((50, 4))) == 0
    x = rng.normal(size=(5000, 8))
    assert diversity(x, times=2000) == pytest.approx(np.sqrt(2 * 8), rel=0.05)  # E|x - x'| ~ sqrt(2D)
    assert diversity(x, seed=1) == diversity(x, seed=1)


def test_r_precision_and_mm_dist():
    m = rng.normal(size=(320, 32))
    r = r_precision(m + 0.01 * rng.normal(size=m.shape), m)
    assert np.allclose(r, 1.0)
    shuffled = r_precision(m[rng.permutation(320)], m)
    assert shuffled[2] < 0.25  # chance: 3 / 32
    assert r[0] <= 1 and np.all(np.diff(shuffled) >= 0)
    assert mm_dist(m, m) == 0 and mm_dist(m, m + np.eye(32)[0] * 3.0) == pytest.approx(3.0)
    with pytest.raises(ValueError, match="at least 32"):
        r_precision(m[:10], m[:10])


def test_r_precision_hand_case():
    # 32 pairs on a line; the text of pair i sits between motion i and i+1, nearer to i+1 for odd i.
    motion = np.arange(32, dtype=float)[:, None]
    text = motion + np.where(np.arange(32) % 2 == 1, 0.6, 0.4)[:, None]
    r1, r2, r3 = r_precision(text, motion, seed=0)
    assert r1 == pytest.approx(16 / 32 + 1 / 32)  # even i, plus i = 31 (no motion 32 above it)
    assert r2 == pytest.approx(1.0)
    assert r3 == 1.0


def test_jerk_hand_cases_and_hard_cut():
    t = np.arange(60, dtype=float)
    cubic = np.zeros((1, 60, 2, 3))
    cubic[0, :, 0, 0] = t**3 / 6  # third difference = 1 everywhere
    assert np.allclose(jerk_curve(cubic), 1.0)
    smooth = np.zeros((4, 60, 5, 3))
    smooth[..., 0] = np.sin(t / 10)[None, :, None]
    cut = smooth.copy()
    cut[:, 30:] += 0.5  # a spliced motion: a jump at frame 30
    level = dataset_jerk_level(smooth)
    assert peak_jerk(cut) > 20 * peak_jerk(smooth)
    assert area_under_jerk(cut, level) > 20 * area_under_jerk(smooth, level)
    masked = jerk_curve(cut, lengths=[20, 20, 60, 60])
    assert np.all(masked[:2, 17:] == 0) and masked[2, 27] > 0


def test_mean_ci():
    m, ci = mean_ci([1.0, 2.0, 3.0, 4.0])
    assert m == 2.5 and ci == pytest.approx(1.96 * np.std([1, 2, 3, 4]) / 2)

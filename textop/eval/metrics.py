"""Generation metrics of the paper as pure functions on arrays (HumanML3D / FlowMDM conventions).

Embeddings are (N, D) arrays from the evaluator; joint positions are (B, T, J, 3) at 50 Hz.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

R_PRECISION_BATCH = 32


def fid(x: np.ndarray, y: np.ndarray) -> float:
    """Frechet distance between Gaussians fitted to feature sets x (N, D) and y (M, D)."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1]:
        raise ValueError(f"fid needs two (N, D) arrays with the same D, got {x.shape} and {y.shape}")
    if len(x) < 2 or len(y) < 2:
        raise ValueError("fid needs at least 2 samples per set")
    mu_x, mu_y = x.mean(0), y.mean(0)
    cov_x, cov_y = np.cov(x, rowvar=False), np.cov(y, rowvar=False)
    covmean = linalg.sqrtm(cov_x @ cov_y)
    if not np.isfinite(covmean).all():  # singular product: nudge both covariances
        eps = 1e-6 * np.eye(len(mu_x))
        covmean = linalg.sqrtm((cov_x + eps) @ (cov_y + eps))
    covmean = np.real(covmean)
    return float(np.sum((mu_x - mu_y) ** 2) + np.trace(cov_x) + np.trace(cov_y) - 2 * np.trace(covmean))


def diversity(x: np.ndarray, times: int = 300, seed: int = 0) -> float:
    """Mean L2 distance between two random index sets of ``times`` samples each (fewer if N is small)."""
    x = np.asarray(x, np.float64)
    n = len(x)
    if n < 2:
        raise ValueError("diversity needs at least 2 samples")
    times = min(times, n)
    rng = np.random.default_rng(seed)
    a, b = rng.choice(n, times, replace=False), rng.choice(n, times, replace=False)
    return float(np.linalg.norm(x[a] - x[b], axis=1).mean())


def _batches(n: int, batch: int, seed: int) -> list[np.ndarray]:
    if n < batch:
        raise ValueError(f"need at least {batch} text-motion pairs, got {n}")
    order = np.random.default_rng(seed).permutation(n)
    return [order[i : i + batch] for i in range(0, n - batch + 1, batch)]


def r_precision(text_emb, motion_emb, top_k: int = 3, batch: int = R_PRECISION_BATCH, seed: int = 0) -> np.ndarray:
    """R@1..R@top_k: in random batches of 32 pairs, how often a text's own motion ranks in its k nearest."""
    t, m = np.asarray(text_emb, np.float64), np.asarray(motion_emb, np.float64)
    if t.shape != m.shape:
        raise ValueError(f"text and motion embeddings must match, got {t.shape} and {m.shape}")
    hits = np.zeros(top_k)
    count = 0
    for idx in _batches(len(t), batch, seed):
        d = np.linalg.norm(t[idx, None, :] - m[None, idx, :], axis=-1)  # (text, motion)
        rank = (d < np.diag(d)[:, None]).sum(axis=1)  # motions strictly closer than the true one
        hits += np.array([(rank < k).sum() for k in range(1, top_k + 1)])
        count += len(idx)
    return hits / count


def mm_dist(text_emb, motion_emb) -> float:
    """Mean distance between each text and its own motion (same value as the batched definition)."""
    t, m = np.asarray(text_emb, np.float64), np.asarray(motion_emb, np.float64)
    return float(np.linalg.norm(t - m, axis=1).mean())


def jerk_curve(positions: np.ndarray, lengths=None) -> np.ndarray:
    """(B, T, J, 3) -> (B, T-3): per frame, the max over joints of the L1 norm of the 3rd difference.

    Differences are per frame (no dt scaling), as FlowMDM; frames past each length are zeroed.
    """
    p = np.asarray(positions, np.float64)
    if p.ndim != 4 or p.shape[-1] != 3:
        raise ValueError(f"positions must be (B, T, J, 3), got {p.shape}")
    j = np.abs(np.diff(p, n=3, axis=1)).sum(-1).max(-1)
    if lengths is not None:
        valid = np.arange(j.shape[1])[None] < (np.asarray(lengths)[:, None] - 3)
        j = np.where(valid, j, 0.0)
    return j


def peak_jerk(positions, lengths=None) -> float:
    """PJ: the maximum of the batch-mean jerk curve over the transition window."""
    return float(jerk_curve(positions, lengths).mean(0).max())


def area_under_jerk(positions, dataset_jerk: float, lengths=None) -> float:
    """AUJ: sum over frames of |mean jerk curve - the dataset's jerk level|."""
    return float(np.abs(jerk_curve(positions, lengths).mean(0) - dataset_jerk).sum())


def dataset_jerk_level(positions, lengths=None) -> float:
    """j_avg: the mean of the jerk curve over real motions (the level AUJ measures against)."""
    return float(jerk_curve(positions, lengths).mean())


def mean_ci(values, z: float = 1.96) -> tuple[float, float]:
    """Mean and 95 % confidence half-width over replications (z * std / sqrt(n))."""
    v = np.asarray(values, np.float64)
    if len(v) < 2:
        return float(v.mean()), float("nan")
    return float(v.mean()), float(z * v.std() / np.sqrt(len(v)))

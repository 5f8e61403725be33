"""Tracking-fidelity metrics exactly as the paper's appendix defines them (PHC convention).

Inputs are link positions (T, J, 3) in metres of the executed (policy) and reference motions, link 0
being the root (pelvis). Errors are returned in millimetres (per frame for E_vel, per frame^2 for E_acc).
"""

from __future__ import annotations

import numpy as np

SUCCESS_THRESHOLD_M = 0.3


def _check(pol: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pol, ref = np.asarray(pol, dtype=np.float64), np.asarray(ref, dtype=np.float64)
    if pol.shape != ref.shape or pol.ndim != 3 or pol.shape[-1] != 3:
        raise ValueError(f"need matching (T, J, 3) link positions, got {pol.shape} and {ref.shape}")
    if len(pol) == 0:
        raise ValueError("empty trajectory")
    return pol, ref


def max_root_relative_error(pol, ref) -> float:
    """e_i = max_t mean_j ||(p_pol[j] - p_pol[0]) - (p_ref[j] - p_ref[0])|| (m)."""
    pol, ref = _check(pol, ref)
    d = np.linalg.norm((pol - pol[:, :1]) - (ref - ref[:, :1]), axis=-1)
    return float(d.mean(axis=1).max())


def g_mpjpe(pol, ref) -> float:
    pol, ref = _check(pol, ref)
    return float(1000.0 * np.linalg.norm(pol - ref, axis=-1).mean())


def mpjpe(pol, ref) -> float:
    pol, ref = _check(pol, ref)
    return float(1000.0 * np.linalg.norm((pol - pol[:, :1]) - (ref - ref[:, :1]), axis=-1).mean())


def e_vel(pol, ref) -> float:
    """Mean over frames and links of ||v_pol - v_ref||, v_t = p_{t+1} - p_t (mm/frame)."""
    pol, ref = _check(pol, ref)
    if len(pol) < 2:
        return float("nan")
    return float(1000.0 * np.linalg.norm(np.diff(pol, axis=0) - np.diff(ref, axis=0), axis=-1).mean())


def e_acc(pol, ref) -> float:
    """Mean over frames and links of ||a_pol - a_ref||, a_t = v_{t+1} - v_t (mm/frame^2)."""
    pol, ref = _check(pol, ref)
    if len(pol) < 3:
        return float("nan")
    return float(1000.0 * np.linalg.norm(np.diff(pol, 2, axis=0) - np.diff(ref, 2, axis=0), axis=-1).mean())


def clip_metrics(pol, ref, fell: bool = False, threshold: float = SUCCESS_THRESHOLD_M) -> dict:
    """All metrics of one executed clip; a clip that fell never succeeds."""
    e = max_root_relative_error(pol, ref)
    return {
        "success": bool(e <= threshold and not fell), "max_err_m": e, "g_mpjpe": g_mpjpe(pol, ref),
        "mpjpe": mpjpe(pol, ref), "e_vel": e_vel(pol, ref), "e_acc": e_acc(pol, ref), "fell": bool(fell),
        "frames": int(len(pol)),
    }  # fmt: skip


def summarize(per_clip: list[dict]) -> dict:
    """Succ over clips; error metrics are frame-weighted means over clips."""
    if not per_clip:
        raise ValueError("no clips to summarise")
    w = np.array([c["frames"] for c in per_clip], dtype=float)
    out = {"clips": len(per_clip), "succ": float(np.mean([c["success"] for c in per_clip])),
           "falls": int(sum(c["fell"] for c in per_clip)), "frames": int(w.sum())}  # fmt: skip
    for k in ("g_mpjpe", "mpjpe", "e_vel", "e_acc"):
        v = np.array([c[k] for c in per_clip], dtype=float)
        ok = np.isfinite(v)
        out[k] = float(np.sum(v[ok] * w[ok]) / max(w[ok].sum(), 1)) if ok.any() else float("nan")
    return out


def eval_row(summary: dict) -> dict:
    """A training run's periodic evaluation, as its metrics row logs it (what ``best.pt`` is chosen by)."""
    return {"eval_succ": float(summary["succ"]), "eval_mpjpe": float(summary["mpjpe"]),
            "eval_g_mpjpe": float(summary["g_mpjpe"]), "eval_falls": int(summary["falls"])}  # fmt: skip

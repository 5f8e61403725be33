"""Training curves of a run (metrics.jsonl) as one PNG (matplotlib, textop.plots)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

PANELS = (("reward", "reward / step"), ("ep_len", "episode length (steps)"), ("success", "episode success"),
          ("assist", "training assist factor"))  # fmt: skip


def read_metrics(run: str | os.PathLike) -> list[dict]:
    path = Path(run) / "metrics.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"no metrics.jsonl in {run}")
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if not rows:
        raise ValueError(f"{path} is empty")
    by_it = {r["it"]: r for r in rows}  # a resumed run may repeat iterations: keep the last
    return [by_it[k] for k in sorted(by_it)]


def _smooth(y: np.ndarray, n: int) -> np.ndarray:
    if len(y) < 3 or n <= 1:
        return y
    n = min(n, len(y))
    c = np.cumsum(np.insert(y, 0, 0.0))
    out = (c[n:] - c[:-n]) / n
    return np.concatenate([y[: n - 1] * 0 + out[0], out])


def plot_curves(run: str | os.PathLike, out: str | os.PathLike, width: int = 1200, panel_h: int = 260) -> Path:
    """One panel per logged quantity against samples: raw (light) and a 20-iteration running mean."""
    from textop.plots import pyplot, save_figure

    rows = read_metrics(run)
    x = np.array([r["steps"] for r in rows], dtype=float)
    panels = [(k, t) for k, t in PANELS if any(k in r for r in rows)]  # runs without an assist: 3 panels
    plt = pyplot()
    dpi = 100
    fig, axes = plt.subplots(len(panels), 1, figsize=(width / dpi, panel_h * len(panels) / dpi), squeeze=False,
                             sharex=True)  # fmt: skip
    for ax, (key, title) in zip(axes[:, 0], panels, strict=True):
        y = np.array([r.get(key, np.nan) for r in rows], dtype=float)
        known = y[np.isfinite(y)]
        ax.plot(x, y, color="#b4c8e6", lw=1)
        ax.plot(x, _smooth(y, 20), color="#143ca0", lw=2)
        ax.set_title(f"{title}   (last {known[-1]:.4g})" if len(known) else title, loc="left", fontsize=10)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("samples")
    fig.tight_layout()
    return save_figure(fig, out, dpi=dpi, tight=False)

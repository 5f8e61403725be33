"""Training curves of a run (metrics.jsonl) as one PNG (matplotlib, textop.plots)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

PANELS = (("reward", "reward / step"), ("ep_len", "episode length (steps)"), ("success", "episode success"),
          ("eval_succ", "Succ on the eval windows (DR on)"), ("eval_mpjpe", "MPJPE on the eval windows (mm)"),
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


def skill_names(data: list[list[dict]]) -> list[str]:
    """Skills with a per-skill evaluation (``eval_<skill>_succ``, textop.tracker.skills) in any run, in log order."""
    names = {}
    for rows in data:
        for row in rows:
            for k in row:
                if k.startswith("eval_") and k.endswith("_succ") and k != "eval_succ":
                    names[k[5:-5]] = None
    return list(names)


def _plot_skills(ax, data, labels, metric: str, skills: list[str]) -> None:
    """One line per skill (and per run, dashed after the first) of ``eval_<skill>_<metric>`` against samples."""
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    last = []
    for k, (rows, label) in enumerate(zip(data, labels, strict=True)):
        for j, skill in enumerate(skills):
            key = f"eval_{skill}_{metric}"
            pts = [(r["steps"], r[key]) for r in rows if key in r]
            if not pts:
                continue
            x, y = np.array(pts, dtype=float).T
            tag = skill if len(data) == 1 else f"{label} {skill}"
            ax.plot(x, y, "o-" if k == 0 else "s--", color=cmap(j % 10), lw=1.5, ms=3, label=tag)
            last.append(f"{skill} {y[-1]:.3g}")
    unit = "Succ" if metric == "succ" else "MPJPE (mm)"
    ax.set_title(f"{unit} per skill on the fixed clips (DR on)   (last: {', '.join(last)})", loc="left", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best", ncol=3)


def plot_curves(run, out: str | os.PathLike, width: int = 1200, panel_h: int = 260, labels=None) -> Path:
    """One panel per logged quantity against samples: raw (light) and a 20-iteration running mean; the periodic
    evaluations as points. ``run`` may be a list of runs (e.g. bootstrapped vs from scratch), one colour each."""
    from textop.plots import pyplot, save_figure

    runs = [run] if isinstance(run, (str, os.PathLike)) else list(run)
    labels = list(labels) if labels else [Path(r).name for r in runs]
    data = [read_metrics(r) for r in runs]
    panels = [(k, t) for k, t in PANELS if any(k in row for rows in data for row in rows)]
    skills = skill_names(data)
    if skills:  # the per-skill evaluation: Succ and MPJPE panels, one line per skill
        panels += [("skill_succ", ""), ("skill_mpjpe", "")]
    plt = pyplot()
    dpi = 100
    fig, axes = plt.subplots(len(panels), 1, figsize=(width / dpi, panel_h * len(panels) / dpi), squeeze=False,
                             sharex=True)  # fmt: skip
    colours = [("#b4c8e6", "#143ca0"), ("#f2c4a6", "#c0501c"), ("#bfe0bf", "#2a7a2a"), ("#ddd", "#444")]
    for ax, (key, title) in zip(axes[:, 0], panels, strict=True):
        if key.startswith("skill_"):
            _plot_skills(ax, data, labels, key[6:], skills)
            continue
        last = []
        for k, (rows, label) in enumerate(zip(data, labels, strict=True)):
            light, dark = colours[k % len(colours)]
            x = np.array([r["steps"] for r in rows], dtype=float)
            y = np.array([r.get(key, np.nan) for r in rows], dtype=float)
            known = np.isfinite(y)
            if not known.any():
                continue
            tag = label if len(runs) > 1 else None
            if key.startswith("eval_"):
                ax.plot(x[known], y[known], "o-", color=dark, lw=1.5, ms=4, label=tag)
            else:
                ax.plot(x, y, color=light, lw=1)
                ax.plot(x, _smooth(y, 20), color=dark, lw=2, label=tag)
            last.append(f"{label} {y[known][-1]:.4g}" if len(runs) > 1 else f"{y[known][-1]:.4g}")
        ax.set_title(f"{title}   (last: {', '.join(last)})", loc="left", fontsize=10)
        ax.grid(alpha=0.3)
        if len(runs) > 1:
            ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel("samples")
    fig.tight_layout()
    return save_figure(fig, out, dpi=dpi, tight=False)

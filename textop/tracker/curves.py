"""Training curves of a run (metrics.jsonl) drawn as one PNG with Pillow (no plotting stack needed)."""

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
    from PIL import Image, ImageDraw

    from textop.motion.motion import atomic_write

    rows = read_metrics(run)
    x = np.array([r["steps"] for r in rows], dtype=float)
    panels = [(k, t) for k, t in PANELS if any(k in r for r in rows)]  # runs without an assist: 3 panels
    img = Image.new("RGB", (width, panel_h * len(panels)), "white")
    draw = ImageDraw.Draw(img)
    left, right, top, bottom = 80, 20, 30, 35
    for p, (key, title) in enumerate(panels):
        y = np.array([r.get(key, np.nan) for r in rows], dtype=float)
        y0 = p * panel_h
        x_lo, x_hi = float(x.min()), float(max(x.max(), x.min() + 1))
        known = y[np.isfinite(y)]
        lo, hi = float(known.min()), float(known.max())
        if hi - lo < 1e-12:
            lo, hi = lo - 0.5, hi + 0.5
        w, h = width - left - right, panel_h - top - bottom

        def pt(xv, yv, x_lo=x_lo, x_hi=x_hi, lo=lo, hi=hi, w=w, h=h, y0=y0):
            return (left + (xv - x_lo) / (x_hi - x_lo) * w, y0 + top + (1 - (yv - lo) / (hi - lo)) * h)

        draw.rectangle([left, y0 + top, left + w, y0 + top + h], outline="black")
        draw.text((left, y0 + 8), f"{title}   (last {known[-1]:.4g})", fill="black")
        for frac in (0.0, 0.5, 1.0):
            v = lo + frac * (hi - lo)
            draw.text((5, pt(x_lo, v)[1] - 6), f"{v:.3g}", fill="gray")
        draw.text((left, y0 + top + h + 5), f"{x_lo:.3g}", fill="gray")
        draw.text((left + w - 120, y0 + top + h + 5), f"{x_hi:.3g} samples", fill="gray")
        for series, color in ((y, (180, 200, 230)), (_smooth(y, 20), (20, 60, 160))):
            pts = [pt(a, b) for a, b in zip(x, series, strict=True) if np.isfinite(b)]
            if len(pts) > 1:
                draw.line(pts, fill=color, width=2)
    return atomic_write(out, lambda tmp: img.save(tmp, format="PNG"))

"""Line plots as PNG through one library (matplotlib, headless): training curves, loss curves."""

from __future__ import annotations

import os
from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, out: str | os.PathLike, dpi: int = 100, tight: bool = True) -> Path:
    """Write ``fig`` as PNG atomically and close it (``tight=False`` keeps the figure's exact pixel size)."""
    from textop.motion.motion import atomic_write

    box = "tight" if tight else None
    try:
        return atomic_write(out, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi, bbox_inches=box))
    finally:
        pyplot().close(fig)

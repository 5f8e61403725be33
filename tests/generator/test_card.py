"""Loss-curve PNGs of the generator's model card."""

import pytest
from PIL import Image

from textop.generator.card import plot_curves


def test_loss_curves_png(tmp_path):
    rows = [
        {"global_step": i, "loss": 1.0 / (i + 1), "val_rec": 0.5 / (i + 1) if i % 5 == 0 else -1} for i in range(50)
    ]
    out = plot_curves(rows, ["loss", "val_rec"], tmp_path / "l.png", "VAE")
    w, h = Image.open(out).size
    assert w > 300 and h > 150
    with pytest.raises(ValueError, match="no values"):
        plot_curves(rows, ["nothing"], tmp_path / "x.png", "none")

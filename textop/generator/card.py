"""Loss-curve PNGs (drawn with Pillow: no plotting dependency) and the model card of a trained run."""

from __future__ import annotations

import json
import math
from pathlib import Path

COLORS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189)]


def read_metrics(run: Path) -> list[dict]:
    path = Path(run) / "metrics.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def plot_curves(rows: list[dict], keys: list[str], path: Path, title: str, size=(640, 360)) -> Path:
    """Log-scale line plot of ``keys`` against global_step (y range printed at the top/bottom left)."""
    from PIL import Image, ImageDraw

    w, h = size
    left, right, top, bottom = 60, 150, 30, 40
    img = Image.new("RGB", size, "white")
    d = ImageDraw.Draw(img)
    series = {k: [(r["global_step"], r[k]) for r in rows if k in r and r[k] > 0] for k in keys}
    pts = [p for s in series.values() for p in s]
    if not pts:
        raise ValueError(f"no values for {keys}")
    x0, x1 = min(p[0] for p in pts), max(p[0] for p in pts) or 1
    lo, hi = math.log10(min(p[1] for p in pts)), math.log10(max(p[1] for p in pts))
    if hi - lo < 1e-6:
        lo, hi = lo - 0.5, hi + 0.5

    def xy(step, v):
        fx = (step - x0) / max(1, x1 - x0)
        fy = (math.log10(v) - lo) / (hi - lo)
        return left + fx * (w - left - right), h - bottom - fy * (h - top - bottom)

    d.rectangle([left, top, w - right, h - bottom], outline="black")
    for e in range(math.floor(lo), math.ceil(hi) + 1):
        if lo <= e <= hi:
            y = xy(x0, 10**e)[1]
            d.line([left - 4, y, left, y], fill="black")
            d.text((5, y - 6), f"1e{e}", fill="black")
    d.text((5, top - 6), f"{10**hi:.3g}", fill="black")
    d.text((5, h - bottom - 6), f"{10**lo:.3g}", fill="black")
    d.text((left, h - bottom + 8), f"step {x0}", fill="black")
    d.text((w - right - 60, h - bottom + 8), f"step {x1}", fill="black")
    d.text((left, 8), title, fill="black")
    for i, (k, s) in enumerate(series.items()):
        c = COLORS[i % len(COLORS)]
        if len(s) > 1:
            d.line([xy(*p) for p in s], fill=c, width=2)
        d.text((w - right + 10, top + 16 * i), k, fill=c)
    path.parent.mkdir(parents=True, exist_ok=True)
    img.save(path)
    return path


def _rep_note(model) -> str:
    rep = model.representation
    return "69-d TextOp features" if rep.name == "ours" else f"{rep.dim}-d {rep.name} representation"


def write_card(run: Path, out_dir: Path, data_note: str) -> Path:
    """Curves + README.md for a finished run into ``out_dir`` (beside the bundled model.pt)."""
    run, out_dir = Path(run), Path(out_dir)
    rows = read_metrics(run)
    vae = [r for r in rows if r["stage"] == "vae"]
    ldm = [r for r in rows if r["stage"] == "ldm"]
    plot_curves(vae, ["loss", "rec", "val_rec"], out_dir / "loss_vae.png", "VAE: train loss, rec, val rec")
    plot_curves(ldm, ["loss", "simple", "rec", "val_rec"], out_dir / "loss_ldm.png", "LDM: loss, simple, rec, val")
    cfg = json.loads((run / "config.json").read_text())
    from textop.generator.model import MotionGenerator

    model = MotionGenerator.load(run / "model.pt")
    last = lambda rs, k: next((r[k] for r in reversed(rs) if k in r), float("nan"))  # noqa: E731
    texts = model.meta.get("texts", [])
    summary = model.meta.get("train_summary", {})
    lines = [
        "# textop default motion generator (`cpu` preset)",
        "",
        f"VAE + latent diffusion text-to-motion generator for the Unitree G1 ({_rep_note(model)}, 50 Hz,",
        "2 history + 8 future frames per primitive). Trained with `textop gen train --preset cpu`.",
        "",
        "## Data",
        data_note,
        "",
        f"Training split: {summary.get('clips', '?')} clips (with mirrored copies), "
        f"{summary.get('hours', 0):.2f} h, {summary.get('samples', '?')} windows.",
        "",
        "## Texts it knows",
        (f"{len(texts)} training texts, e.g. " if len(texts) > 24 else "")
        + ", ".join(f"`{t}`" for t in texts[:24])
        + ". Other texts are embedded by MiniLM and land near the",
        "closest of these.",
        "",
        "## Training",
        f"- VAE {cfg['train']['vae']['steps']} steps, LDM {cfg['train']['ldm']['steps']} steps, "
        f"batch {cfg['train']['batch_size']}, lr {cfg['train']['vae']['lr']} (linear anneal to 10 %).",
        (
            f"- windows drawn with weight count(text)^-{cfg['train']['text_balance']:g} (`train.text_balance`)"
            if cfg["train"].get("text_balance")
            else "- windows drawn uniformly (`train.text_balance` 0)"
        )
        + (
            "; left-side texts sampled as the mirror image of their right-side text, their own primitives "
            "getting no loss (`data.canonical_side`)"
            if cfg["data"].get("canonical_side")
            else ""
        )
        + (
            f"; labels swapped for a paraphrase (`textop.text.paraphrase`) with probability "
            f"{cfg['train']['paraphrase']:g} (`train.paraphrase`)"
            if cfg["train"].get("paraphrase")
            else ""
        )
        + ".",
        f"- d_model {cfg['vae']['net']['d_model']}, FFN {cfg['vae']['net']['ff_dim']}, "
        f"VAE {cfg['vae']['net']['layers']} / LDM {cfg['denoiser']['net']['layers']} layers, "
        f"latent 1x{cfg['vae']['latent_dim']}, latent std {float(model.vae.latent_std):.3f}.",
        f"- Final VAE: train rec {last(vae, 'rec'):.4f}, val rec {last(vae, 'val_rec'):.4f}, "
        f"val joint MAE {last(vae, 'val_dof_mae_rad'):.4f} rad.",
        f"- Final LDM: simple {last(ldm, 'simple'):.4f}, rec {last(ldm, 'rec'):.4f}, "
        f"val rec {last(ldm, 'val_rec'):.4f}.",
        "",
        "![VAE losses](loss_vae.png) ![LDM losses](loss_ldm.png)",
        "",
    ]
    (out_dir / "README.md").write_text("\n".join(lines))
    return out_dir / "README.md"

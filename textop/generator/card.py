"""Loss-curve PNGs (matplotlib, textop.plots) and the model card of a trained run."""

from __future__ import annotations

import json
from pathlib import Path


def read_metrics(run: Path) -> list[dict]:
    path = Path(run) / "metrics.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def plot_curves(rows: list[dict], keys: list[str], path: Path, title: str, size=(640, 360)) -> Path:
    """Log-scale line plot of ``keys`` against global_step."""
    from textop.plots import pyplot, save_figure

    series = {k: [(r["global_step"], r[k]) for r in rows if k in r and r[k] > 0] for k in keys}
    if not any(series.values()):
        raise ValueError(f"no values for {keys}")
    fig, ax = pyplot().subplots(figsize=(size[0] / 100, size[1] / 100))
    for k, s in series.items():
        if s:
            ax.plot([p[0] for p in s], [p[1] for p in s], label=k, lw=1.5)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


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

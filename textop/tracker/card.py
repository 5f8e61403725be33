"""Bundle a trained tracker run: self-contained ONNX, training curves and a model card with its figures."""

from __future__ import annotations

import json
import os
from pathlib import Path

from textop.motion.motion import atomic_write

MAX_BUNDLE_MB = 20.0
RESIDUAL_PRIOR = "holosoma-inference 0.1.3's PPO G1 walking policy (Apache-2.0, Amazon FAR)"


def _metrics_table(reports: list[Path]) -> list[str]:
    lines = [
        "| evaluation | clips | Succ | g-MPJPE | MPJPE | E_acc | E_vel | falls |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for path in reports:
        r = json.loads(Path(path).read_text())
        o = r["overall"]
        what = f"{Path(path).stem} (DR {'on' if r.get('dr') else 'off'}"
        what += f", {r['window_s']:g}-s windows)" if r.get("window_s") else ")"
        lines.append(f"| {what} | {o['clips']} | {o['succ']:.3f} | {o['g_mpjpe']:.1f} | {o['mpjpe']:.1f} | "
                     f"{o['e_acc']:.2f} | {o['e_vel']:.2f} | {o['falls']} |")  # fmt: skip
    return lines


def bundle(run: str | os.PathLike, out_dir: str | os.PathLike, reports=(), data_note: str = "") -> Path:
    """Export ``run`` to ``out_dir``/policy.onnx with curves.png and MODEL_CARD.md; returns the card path."""
    from textop.tracker.curves import plot_curves, read_metrics
    from textop.tracker.export import export_onnx
    from textop.tracker.train import RunDir

    run, out = RunDir(run), Path(out_dir)
    ckpt = run.latest()
    if ckpt is None:
        raise FileNotFoundError(f"no checkpoint in {run.path}")
    out.mkdir(parents=True, exist_ok=True)
    onnx = export_onnx(run.path, out / "policy.onnx")
    size_mb = onnx.stat().st_size / 1e6
    if size_mb > MAX_BUNDLE_MB:
        onnx.unlink()
        raise ValueError(f"policy is {size_mb:.1f} MB, more than the {MAX_BUNDLE_MB:g} MB a bundle may hold")
    plot_curves(run.path, out / "curves.png")
    cfg, rows = run.config(), read_metrics(run.path)
    last = rows[-1]
    import torch

    clips = torch.load(ckpt, weights_only=False, map_location="cpu").get("clips", [])
    table = _metrics_table(list(reports)) if reports else ["(no evaluation given)"]
    card = [
        "# textop bundled tracker policy", "",
        f"Trained with `textop track train --preset {cfg.preset}"
        f"{' --bootstrap residual' if cfg.env.base == 'hybrid' else ''}` (PPO from rsl-rl-lib, asymmetric "
        "actor-critic, "
        f"actor {list(cfg.ppo.actor_hidden)}, critic {list(cfg.ppo.critic_hidden)}, {cfg.env.num_envs} envs x "
        f"{cfg.ppo.steps_per_env} steps, lr {cfg.ppo.learning_rate:g} ({cfg.ppo.schedule}), seed {cfg.seed}).", "",
        f"- checkpoint: `{ckpt.name}`, iteration {last['it']}, **{last['steps']:,} samples**, "
        f"**{last['wall_s'] / 3600:.2f} h** of training on the 2-core CPU",
        f"- last training window: reward/step {last['reward']:.4f}, episode length {last['ep_len']:.0f} steps, "
        f"episode success {last['success']:.2f}, assist {last.get('assist', 0.0):.3f}",
        f"- observations: actor {cfg.env.obs.future_steps}-step reference window (431-d), critic + 14 key bodies "
        "(557-d); DR: friction, restitution, joint offsets, torso COM, pushes every 1-3 s",
        f"- ONNX: {size_mb:.1f} MB, one file, normaliser folded in, BeyondMimic-style metadata",
        *([f"- feed-forward arms {cfg.env.arm_feedforward:g}, legs and waist {cfg.env.body_feedforward:g}: the policy "
           "outputs a residual on top of the reference joint angles (`env.arm_feedforward`, `env.body_feedforward`; "
           "the ONNX graph adds the term, so its output is a full action)"]
          if cfg.env.arm_feedforward or cfg.env.body_feedforward else []),
        *([f"- a residual on the locomotion-backed controller: joint targets = the hybrid controller's (legs and waist "
           f"from {RESIDUAL_PRIOR}, arms on the reference) + {cfg.env.residual_scale:g} x action scale x action; "
           f"output layer zero at the start (the run begins as the hybrid), critic warm-up {cfg.ppo.critic_warmup} "
           "iterations; the ONNX graph holds both, prior weights embedded (its license in the metadata)"]
          if cfg.env.base == "hybrid" else []),
        "",
        "## Data", "", data_note or "(not stated)", "", "Clips: " + (", ".join(f"`{c}`" for c in clips) or "?"), "",
        "## Metrics (`textop track eval`)", "", *table,
        "", "Training curves: `curves.png`.", "",
    ]  # fmt: skip
    path = out / "MODEL_CARD.md"
    atomic_write(path, lambda tmp: Path(tmp).write_text("\n".join(card)))
    return path

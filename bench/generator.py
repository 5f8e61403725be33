"""Milliseconds per generated primitive (5 denoiser steps with batched CFG + VAE decode).

Rows: preset x backend (torch, ONNX Runtime fp32, ONNX int8 dynamic quantisation, and for a model with a latent
mirror the ``--symmetric`` graph) x threads (1, 2).
``model`` = the sampling graph alone; ``step`` = StreamingGenerator.step (adds text-cache lookup,
feature decoding and Motion validation). Medians over --reps primitives after warm-up. The int8 rows
also state the output error vs fp32 on the same inputs (normalised features and joint angles).
Weights: the bundled/--model file for `cpu` when present, else random (speed does not depend on them).
Usage: .venv/bin/python bench/generator.py [--reps 50] [--presets cpu paper] [--model PATH]
       .venv/bin/python bench/generator.py --behaviour [--model PATH] [--seeds 20]   # behaviour pass counts
       .venv/bin/python bench/generator.py --vocabulary bench/vocabulary.tsv [--seeds 3]  # phrasings people type
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from textop.generator.stream import GESTURE_TEMPERATURE, ONSET_BOOST


def median_ms(fn, reps: int, warm: int = 5) -> tuple[float, float]:
    """(median wall ms, mean process-CPU ms): CPU time is what a loaded shared machine cannot distort
    (for 1 thread it equals wall time on an idle core; for 2 threads it sums both)."""
    for _ in range(warm):
        fn()
    ts = []
    c0 = time.process_time()
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts)), 1e3 * (time.process_time() - c0) / reps


def load(preset: str, model_path):
    from textop.generator.config import get_preset
    from textop.generator.model import MotionGenerator, bundled_model_path

    if preset == "cpu":
        path = Path(model_path) if model_path else bundled_model_path()
        if path.is_file():
            m = MotionGenerator.load(path)
            if m.config.preset == "cpu":
                return m, str(path)
    torch.manual_seed(0)
    return MotionGenerator(get_preset(preset)).eval(), "random weights"


def behaviour(model_path, data=None, seeds: int = 3, symmetric: bool = False, cfg: float | None = None,
              raw_heading: bool = False, onset_boost: float = ONSET_BOOST,
              gesture_temperature: float = GESTURE_TEMPERATURE) -> None:  # fmt: skip
    """The issue's acceptance checks on a trained model (default: the bundled one), printed."""
    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.schedule import generate_schedule, parse_schedule
    from textop.generator.stream import StreamingGenerator
    from textop.robot import wrist_heights

    torch.set_num_threads(1)
    model = MotionGenerator.load(model_path or bundled_model_path())

    def run(spec, seed):
        gen = StreamingGenerator(model, seed=seed, symmetric=symmetric, cfg_scale=cfg,
                                 heading_calibration=not raw_heading, onset_boost=onset_boost,
                                 gesture_temperature=gesture_temperature)  # fmt: skip
        return generate_schedule(gen, parse_schedule(spec))[0]

    travel = lambda m: float(np.linalg.norm(m.root_pos[-1, :2] - m.root_pos[0, :2]))  # noqa: E731
    wrists = lambda m: wrist_heights(m.root_pos, m.root_quat, m.dof_pos)  # noqa: E731
    n = seeds
    walk = np.array([travel(run("walk:3", s)) for s in range(n)])
    run_ = np.array([travel(run("run:3", s)) for s in range(n)])
    stand = [run("stand:3", s) for s in range(n)]
    stand_travel = np.array([travel(m) for m in stand])
    stand_hand = np.array([wrists(m).max() for m in stand])
    lr = np.array([np.subtract(*wrists(run("stand:1, wave left hand:3", s))[50:].mean(0)) for s in range(n)])
    rl = np.array([np.subtract(*wrists(run("stand:1, wave right hand:3", s))[50:].mean(0)) for s in range(n)])
    print(f"{model_path or 'bundled model'}: {n} seeds (0..{n - 1})")
    print(f"walk 3 s >= 1 m: {np.sum(walk >= 1)}/{n} (min {walk.min():.2f}, median {np.median(walk):.2f} m)")
    print(f"run 3 s: median {np.median(run_):.2f} m (min {run_.min():.2f})")
    print(f"stand 3 s < 0.3 m: {np.sum(stand_travel < 0.3)}/{n} (max {stand_travel.max():.2f} m); "
          f"highest wrist above pelvis: median {np.median(stand_hand):.2f}, max {stand_hand.max():.2f} m")  # fmt: skip
    print(f"wave left L > R + 0.05: {np.sum(lr > 0.05)}/{n} (L - R min {lr.min():+.2f}, median {np.median(lr):+.2f} m)")
    print(f"wave right R > L + 0.05: {np.sum(rl < -0.05)}/{n} (R - L min {-rl.max():+.2f}, "
          f"median {-np.median(rl):+.2f} m)")  # fmt: skip
    from textop.motion.contacts import foot_metrics

    feet = []
    for seed in range(n):
        m = run("stand:1, walk:4", seed)
        w = m.slice(m.labels[1][0], m.num_frames)
        feet.append(foot_metrics(w.root_pos, w.root_quat, w.dof_pos, w.fps))
    clear = np.array([f.swing_clearance_cm for f in feet])
    print(f"walk 4 s feet: median swing clearance {np.nanmedian(clear):.2f} cm (per seed {np.nanmin(clear):.2f}-"
          f"{np.nanmax(clear):.2f}; >= 1.5 cm on {np.sum(clear >= 1.5)}/{n}), p10 "
          f"{np.nanmedian([f.swing_clearance_p10_cm for f in feet]):.2f} cm, skating "
          f"{np.median([f.skating_cm_s for f in feet]):.1f} cm/s, floating "
          f"{np.median([f.floating_pct for f in feet]):.1f} %")  # fmt: skip
    from textop.data.primitives import load_motion_folder

    m = run("walk:1.5, stand:1.5, run:1.5, walk:1.5, dance:1.5", 1)
    jump = np.abs(np.diff(m.dof_pos, axis=0)).max()
    print(f"text switches: largest joint change between frames {jump:.3f} rad", end="")
    data = Path(data) if data else Path(__file__).resolve().parents[1] / "data" / "corpus" / "clips"
    if data.is_dir():
        ref = max(np.abs(np.diff(x.dof_pos, axis=0)).max() for x in load_motion_folder(data))
        print(f" (largest in {data}: {ref:.3f} rad)")
    else:
        print(" (no --data folder to compare with)")
    from textop.eval.behaviour import Span

    for text in ("walk", "run", "walk backwards", "wave right hand"):  # a command held for a minute: does it circle?
        turns = []
        for seed in range(n):
            m = run(f"stand:1, {text}:60", seed)
            turns.append(np.degrees(Span.of(m, m.labels[1][0]).yaw))
        print(f"60 s of {text!r}: heading change median |{np.median(np.abs(turns)):.0f}| deg (per seed "
              f"{' '.join(f'{t:+.0f}' for t in turns)})")  # fmt: skip


def vocabulary(model_path, path, seeds: int = 3, show_failures: int = 3, symmetric: bool = False,
               cfg: float | None = None, raw_heading: bool = False,
               onset_boost: float = ONSET_BOOST, gesture_temperature: float = GESTURE_TEMPERATURE) -> dict:  # fmt: skip
    """Share of phrasings whose generated motion passes its behaviour's kinematic rule (textop.eval.behaviour),
    per behaviour and overall, each phrase after 1 s of "stand" for 4 s, on seeds 0..N-1; the headline is the
    share of the unseen phrasings (``taught_phrasings``), then the taught ones' apart."""
    from textop.eval.behaviour import RULES, judge, read_vocabulary, taught_phrasings
    from textop.generator.compose import compositions
    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.schedule import generate_schedule
    from textop.generator.stream import StreamingGenerator, model_vocabulary
    from textop.motion.mirror import canonical_side

    torch.set_num_threads(1)
    model = MotionGenerator.load(model_path or bundled_model_path())
    rows = read_vocabulary(path)
    vocab = model_vocabulary(model)
    composed = compositions(model)
    similarity = {p: vocab.understand(p).similarity for _, p in rows}
    results: dict[str, list[tuple[str, int, bool]]] = {}
    motions: dict[tuple, tuple] = {}  # phrasings understood alike give the same motion: generate it once
    acted: dict[str, dict[tuple, list[str]]] = {}  # behaviour -> (text acted on, held still?) -> its phrasings
    t0 = time.perf_counter()
    for i, (behaviour, phrase) in enumerate(rows):
        for seed in range(seeds):
            gen = StreamingGenerator(model, seed=seed, symmetric=symmetric, cfg_scale=cfg,
                                     heading_calibration=not raw_heading, onset_boost=onset_boost,
                                     gesture_temperature=gesture_temperature)  # fmt: skip
            key = (gen.acted_text(phrase), gen.is_stationary(phrase), seed)
            if seed == 0:
                acted.setdefault(behaviour, {}).setdefault(key[:2], []).append(phrase)  # one motion per seed
            if key not in motions:
                m, _ = generate_schedule(gen, [("stand", 1.0), (phrase, 4.0)])
                motions[key] = (m, m.labels[1][0])
            m, start = motions[key]
            results.setdefault(behaviour, []).append((phrase, seed, judge(behaviour, m, start)))
        if (i + 1) % 20 == 0:
            print(f"  {i + 1}/{len(rows)} phrases ({time.perf_counter() - t0:.0f} s)", flush=True)
    total = [ok for r in results.values() for *_, ok in r]
    print(f"{model_path or 'bundled model'}{' (symmetric)' if symmetric else ''}"
          f"{' (raw heading)' if raw_heading else ''}{f' at guidance {cfg}' if cfg is not None else ''}"
          f"{f' (onset boost {onset_boost:g})' if onset_boost != ONSET_BOOST else ''}"
          f"{f' (gesture temperature {gesture_temperature:g})' if gesture_temperature != GESTURE_TEMPERATURE else ''}: "
          f"{len(rows)} phrasings x {seeds} "
          f"seeds from {path}")  # fmt: skip
    grammar, tuned = taught_phrasings(path, rows, model.meta.get("texts") or [])

    def group_share(keep) -> tuple[int, float]:
        runs = [ok for r in results.values() for p, _, ok in r if keep(p)]
        return len(runs) // seeds, float(np.mean(runs)) if runs else float("nan")

    unseen = group_share(lambda p: p not in grammar and p not in tuned)
    if unseen[0]:
        print(f"  unseen phrasings (in no grammar, seen by no tuning): {unseen[0]} of {len(rows)}, {unseen[1]:.1%}")
    else:
        print(f"  unseen phrasings: none in {path} (its header does not declare it held out: every phrasing was run "
              "while the grammar and the knobs were tuned); bench/vocabulary_heldout.tsv holds unseen ones")
    for behaviour, r in results.items():
        share = np.mean([ok for *_, ok in r])
        failed = sorted({p for p, _, ok in r if not ok})
        print(f"  {behaviour:14s} {share:6.1%}  ({RULES[behaviour]})"
              + (f"\n      failing: {'; '.join(failed[:show_failures])}{' ...' if len(failed) > show_failures else ''}"
                 if failed else ""))  # fmt: skip
        # What the share rests on: each text acted on (composed: sampled from its parts), its phrasings, and pass
        # (+) or fail (-) per seed.
        passed = {(p, seed): ok for p, seed, ok in r}
        print("      acted as: " + ", ".join(
            f"{text!r}{' (composed)' if canonical_side(text)[0] in composed else ''} x{len(ps)} "
            + "".join("+" if passed[ps[0], s] else "-" for s in range(seeds))
            for (text, _), ps in sorted(acted[behaviour].items(), key=lambda kv: -len(kv[1]))))  # fmt: skip
    print(f"  {'all':14s} {np.mean(total):6.1%}")
    taught = group_share(lambda p: p in grammar or p in tuned)
    in_grammar, by_tuning = group_share(grammar.__contains__), group_share(tuned.__contains__)
    more = f"{by_tuning[0]} more seen by tuning: {by_tuning[1]:.1%}" if by_tuning[0] else "no other seen by tuning"
    print(f"  taught: {taught[0]} phrasings, {taught[1]:.1%} ({in_grammar[0]} the grammar or the model's texts contain "
          f"verbatim: {in_grammar[1]:.1%}; {more})")
    print(f"  unseen: {unseen[0]} phrasings" + (f", {unseen[1]:.1%}" if unseen[0] else ""))
    # The "understood as" threshold: refusing phrases below it trades commands refused for wrong motions avoided.
    print("threshold trade-off (similarity to the nearest training text; refused phrases change nothing):")
    print(f"  {'threshold':>9} {'refused':>8} {'pass of accepted':>17} {'wrong motions':>14}")
    runs = [(similarity[p], ok) for r in results.values() for p, _, ok in r]
    for tau in (0.0, 0.4, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.9):
        acc = [ok for sim, ok in runs if sim >= tau]
        print(f"  {tau:9.2f} {1 - len(acc) / len(runs):8.1%} {np.mean(acc) if acc else float('nan'):17.1%} "
              f"{sum(not ok for ok in acc) / len(runs):14.1%}")  # fmt: skip
    return {b: float(np.mean([ok for *_, ok in r])) for b, r in results.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=50)
    ap.add_argument("--presets", nargs="+", default=["cpu", "paper"])
    ap.add_argument("--model", default=None, help="model.pt for the cpu preset")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--behaviour", action="store_true", help="acceptance checks of a trained model instead")
    ap.add_argument("--data", default=None, help="the model's training motions (default: data/corpus/clips)")
    ap.add_argument("--seeds", type=int, default=3, help="--behaviour/--vocabulary: seeds 0..N-1 per check")
    ap.add_argument("--vocabulary", default=None, metavar="FILE",
                    help="behaviour<TAB>phrase file (bench/vocabulary.tsv): pass share per behaviour")  # fmt: skip
    ap.add_argument(
        "--cfg", type=float, default=None, help="--behaviour/--vocabulary: guidance scale (default: the model's, 5)"
    )
    ap.add_argument("--symmetric", action="store_true",
                    help="--behaviour/--vocabulary: texts naming no side sampled mirror-symmetrically")  # fmt: skip
    ap.add_argument("--raw-heading", action="store_true",
                    help="--behaviour/--vocabulary: leave out the model's heading calibration, course hold "
                         "and in-place texts")  # fmt: skip
    ap.add_argument("--onset-boost", type=float, default=ONSET_BOOST,
                    help=f"--behaviour/--vocabulary: guidance a new gesture (an in-place text other than a stand) "
                         f"starts at, times --cfg (default {ONSET_BOOST:g}; 1: none)")  # fmt: skip
    ap.add_argument("--gesture-temperature", type=float, default=GESTURE_TEMPERATURE,
                    help=f"--behaviour/--vocabulary: scale of a gesture's diffusion noise (default "
                         f"{GESTURE_TEMPERATURE:g}; 1: none)")  # fmt: skip
    args = ap.parse_args()
    opts = dict(seeds=args.seeds, symmetric=args.symmetric, cfg=args.cfg, raw_heading=args.raw_heading,
                onset_boost=args.onset_boost, gesture_temperature=args.gesture_temperature)  # fmt: skip
    if args.vocabulary:
        vocabulary(args.model, args.vocabulary, **opts)
        return
    if args.behaviour:
        behaviour(args.model, args.data, **opts)
        return

    import onnxruntime as ort

    from textop.generator.export import OnnxSampler, export_sampler, quantize_sampler
    from textop.generator.stream import StreamingGenerator, sample_future
    from textop.generator.symmetry import latent_mirror
    from textop.text.base import TextEncoder

    class FixedText(TextEncoder):
        name = "fixed"

        def __init__(self, dim: int):
            super().__init__()
            self.dim = dim

        def _embed(self, texts):
            return np.ones((len(texts), self.dim)) / np.sqrt(self.dim)

    tmp = Path(tempfile.mkdtemp(prefix="bench_gen_"))
    print(f"machine: {os.cpu_count()} cpus, load average {os.getloadavg()[0]:.2f}, torch {torch.__version__}, "
          f"onnxruntime {ort.__version__}")  # fmt: skip
    print(f"{'preset':<7}{'weights':<9}{'backend':<10}{'threads':>7}{'model ms':>10}{'cpu ms':>8}{'step ms':>9}"
          f"{'cpu ms':>8}  notes   (ms = median wall, cpu ms = process CPU per primitive)")  # fmt: skip
    for preset in args.presets:
        model, source = load(preset, args.model)
        c = model.config
        n_params = sum(p.numel() for p in model.parameters()) / 1e6
        fp32 = export_sampler(model, tmp / f"{preset}.onnx")
        int8 = quantize_sampler(model, fp32, tmp / f"{preset}.int8.onnx")
        sym = export_sampler(model, tmp / f"{preset}.sym.onnx", mirror=True) if latent_mirror(model) else None
        rng = np.random.default_rng(0)
        hist = torch.from_numpy(rng.standard_normal((1, c.data.history, 69)).astype(np.float32)) * 0.5
        text = torch.full((1, c.denoiser.text_dim), c.denoiser.text_dim**-0.5)
        fixed = FixedText(c.denoiser.text_dim)
        noises = torch.randn(c.diffusion.steps, 1, c.vae.latent_tokens, c.vae.latent_dim)
        wlabel = "trained" if source != "random weights" else "random"
        print(f"# {preset}: {n_params:.1f} M params, weights: {source}", flush=True)
        for threads in args.threads:
            torch.set_num_threads(threads)
            with torch.inference_mode():
                t_model = median_ms(lambda a=(model, hist, text, noises): sample_future(*a, 5.0), args.reps)
            g = StreamingGenerator(model, text_encoder=fixed)
            t_step = median_ms(lambda g=g: g.step("walk"), args.reps)
            print(f"{preset:<7}{wlabel:<9}{'torch':<10}{threads:>7}{t_model[0]:>10.2f}{t_model[1]:>8.2f}"
                  f"{t_step[0]:>9.2f}{t_step[1]:>8.2f}  {n_params:.1f} M params")  # fmt: skip
            for name, path in (("onnx", fp32), ("onnx-int8", int8)):
                s = OnnxSampler(model, path, threads=threads)
                h, tx, nz = hist.numpy(), text.numpy(), noises.numpy()
                t_model = median_ms(lambda s=s, a=(h, tx, nz): s.run(*a, 5.0), args.reps)
                g = StreamingGenerator(model, text_encoder=fixed, backend="onnx", onnx_path=path, threads=threads)
                t_step = median_ms(lambda g=g: g.step("walk"), args.reps)
                note = ""
                if name == "onnx-int8":
                    ref = OnnxSampler(model, fp32, threads=threads)
                    errs, dof_err, mags = [], [], []
                    for _ in range(20):
                        hh = (rng.standard_normal(h.shape) * 0.5).astype(np.float32)
                        nn_ = rng.standard_normal(nz.shape).astype(np.float32)
                        a, b = ref.run(hh, tx, nn_, 5.0), s.run(hh, tx, nn_, 5.0)
                        errs.append(np.abs(a - b).mean())
                        mags.append(np.abs(a).mean())
                        std = model.feat_std.numpy()[11:40]
                        dof_err.append(np.abs((a - b)[..., 11:40] * std).max())
                    note = (f"vs fp32: mean |err| {np.mean(errs):.4f} ({100 * np.mean(errs) / np.mean(mags):.1f} % "
                            f"of mean |out|), max joint err {np.max(dof_err):.4f} rad")  # fmt: skip
                print(f"{preset:<7}{wlabel:<9}{name:<10}{threads:>7}{t_model[0]:>10.2f}{t_model[1]:>8.2f}"
                      f"{t_step[0]:>9.2f}{t_step[1]:>8.2f}  {note}")  # fmt: skip
            if sym is not None:  # the --symmetric graph: a sideless text runs on both mirror images
                s = OnnxSampler(model, sym, threads=threads)
                t_model = median_ms(lambda s=s, a=(h, tx, nz): s.run(*a, 5.0, 1.0), args.reps)
                g = StreamingGenerator(model, text_encoder=fixed, backend="onnx", onnx_path=sym, threads=threads,
                                       symmetric=True)  # fmt: skip
                t_step = median_ms(lambda g=g: g.step("walk"), args.reps)
                print(f"{preset:<7}{wlabel:<9}{'onnx-sym':<10}{threads:>7}{t_model[0]:>10.2f}{t_model[1]:>8.2f}"
                      f"{t_step[0]:>9.2f}{t_step[1]:>8.2f}  --symmetric (mirror input 1)")  # fmt: skip


if __name__ == "__main__":
    main()

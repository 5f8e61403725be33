"""`textop gen ...` (train, label-takes, export) and `textop generate` (text stream -> Motion)."""

from __future__ import annotations

import logging

log = logging.getLogger("textop.gen")
REPRESENTATION_NAMES = ("ours", "beyondmimic", "humanml3d", "robotmdm")  # textop.motion.representations


def sampling_args(p) -> None:
    """How the stream samples (textop.generator.stream.StreamingGenerator), for every command that runs one."""
    p.add_argument("--cfg", type=float, default=None, help="classifier-free guidance scale (default: the model's, 5)")
    p.add_argument("--onset-boost", type=float, default=None,
                   help="guidance a new gesture (a text done in place other than a stand) starts at, as a multiple "
                        "of --cfg, easing back to it over 2 s (default 3; 1: none)")  # fmt: skip
    p.add_argument("--gesture-temperature", type=float, default=None,
                   help="scale of a gesture's diffusion noise: below 1 keeps it nearer its text's own motion "
                        "(default 0.6; 1: none)")  # fmt: skip
    p.add_argument("--symmetric", action="store_true",
                   help="sample texts naming no side mirror-symmetrically (textop.generator.symmetry)")  # fmt: skip


def sampling_options(args) -> dict:
    """What ``sampling_args`` parsed, as keywords of StreamingGenerator (and of RunOptions, which passes them on)."""
    return dict(cfg_scale=args.cfg, onset_boost=args.onset_boost, gesture_temperature=args.gesture_temperature,
                symmetric=args.symmetric)  # fmt: skip


def register(sub) -> None:
    p = sub.add_parser("gen", help="train and export the text-conditioned motion generator")
    gsub = p.add_subparsers(dest="gen_command", metavar="ACTION", required=True)

    tr = gsub.add_parser("train", help="train VAE then latent denoiser (torchrun for several processes)")
    tr.add_argument("--preset", default="cpu", choices=["cpu", "paper"])
    tr.add_argument("--data", help="folder of labelled textop .npz motions (not needed with --resume)")
    tr.add_argument("--out", required=True, help="run folder, e.g. runs/NAME")
    tr.add_argument("--resume", action="store_true", help="continue from OUT/checkpoints/last.pt")
    tr.add_argument("--init", default=None, metavar="MODEL.pt",
                    help="a new run that continues a trained model (e.g. the bundled one) in its LDM stage: its "
                         "config and weights, then --set overrides")  # fmt: skip
    tr.add_argument("--init-stage", default="ldm", choices=["vae", "ldm"],
                    help="with --init: start by fine-tuning its VAE (vae; e.g. after a corpus rebuild changed "
                         "the motion) or go straight to the denoiser (ldm, default)")  # fmt: skip
    tr.add_argument("--threads", type=int, default=None, help="torch threads per process")
    tr.add_argument("--seed", type=int, default=None)
    tr.add_argument("--representation", default=None, choices=REPRESENTATION_NAMES,
                    help="per-frame motion feature for a new run (default: ours, the 69-d TextOp feature; the "
                    "others are the paper's baselines); stored in the run config, so --resume keeps it")  # fmt: skip
    tr.add_argument("--steps", type=int, default=None, help="stop after this many steps (then --resume)")
    tr.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a config value, e.g. train.batch_size=32 (repeatable); with --resume it "
                    "changes the run's saved config, e.g. train.ldm.steps=6000 to train longer")  # fmt: skip
    tr.set_defaults(func=cmd_train)

    lab = gsub.add_parser("label-takes", help="labelled copies of LAFAN1-G1 motions (take name + 'stand')")
    lab.add_argument("sources", nargs="+", help="textop .npz files or folders")
    lab.add_argument("--out", required=True)
    lab.set_defaults(func=cmd_label_takes)

    bd = gsub.add_parser("bundle", help="copy a finished run's model.pt + model card into textop/assets/generator")
    bd.add_argument("run", help="run folder with model.pt, metrics.jsonl, config.json")
    bd.add_argument("--checkpoint", default=None,
                    help="bundle this training checkpoint (e.g. RUN/checkpoints/last.pt; its EMA weights if it has "
                         "them) instead of the run's model.pt")  # fmt: skip
    bd.add_argument("--out", default=None, help="destination folder (default: the package's assets)")
    bd.add_argument("--data-note", default=None, help="markdown paragraph on data sources and licenses")
    bd.add_argument("--data", default=None,
                    help="training data: (re)computes the rest pose the stream starts from and fits the heading "
                         "calibration")  # fmt: skip
    bd.set_defaults(func=cmd_bundle)

    ca = gsub.add_parser("calibrate", help="fit a model's per-text heading calibration, and find the texts it does "
                         "in place, against its training data (textop.generator.heading; `bundle --data` does it "
                         "too)")  # fmt: skip
    ca.add_argument("--model", default=None, help="model.pt (default: the bundled one)")
    ca.add_argument("--data", required=True, help="the folder of labelled .npz motions the model was trained on")
    ca.add_argument("--out", default=None, help="write the calibrated model here (default: replace --model)")
    ca.set_defaults(func=cmd_calibrate)

    co = gsub.add_parser("compose", help="sample a training text as a weighted composition of others the model "
                         "does better (textop.generator.compose), and refit its heading offset")  # fmt: skip
    co.add_argument("--model", default=None, help="model.pt (default: the bundled one)")
    co.add_argument("--text", required=True, help="the training text, e.g. 'walk forward and to the right'")
    co.add_argument(
        "--part",
        action="append",
        default=[],
        metavar="TEXT=WEIGHT",
        help="a training text and its weight, e.g. 'walk=0.75' (repeat; weights are normalised)",
    )
    co.add_argument("--clear", action="store_true", help="sample the text as itself again")
    co.add_argument("--out", default=None, help="write the model here (default: replace --model)")
    co.set_defaults(func=cmd_compose)

    st = gsub.add_parser("streams", help="generated text streams as motion files (tracker training/eval data)")
    st.add_argument("--out", required=True, help="folder for gen_NNN.npz")
    st.add_argument("--count", type=int, default=80, help="streams to generate")
    st.add_argument("--texts", default="gestures+moves",
                    help="gestures | whole-body | SET+moves (every other stream also walks and turns) | all (the "
                         "model's training texts) | a ';'-separated list")  # fmt: skip
    st.add_argument("--commands", type=int, default=5, help="commands per stream, 2-5 s each")
    st.add_argument("--seed", type=int, default=4, help="draws the schedules")
    st.add_argument("--seed-base", type=int, default=1000, help="stream i is generated with seed seed-base + i")
    st.add_argument("--min-pelvis", type=float, default=0.6, help="drop streams whose pelvis goes lower (falls)")
    st.add_argument("--model", default=None, help="generator model.pt (default: bundled)")
    st.set_defaults(func=cmd_streams)

    ex = gsub.add_parser("export", help="export a model's sampler to ONNX")
    ex.add_argument("--model", default=None, help="model.pt (default: bundled)")
    ex.add_argument("--out", required=True, help="sampler.onnx")
    ex.add_argument("--int8", action="store_true", help="int8 weights (memory-bound paper-size model: ~4x faster)")
    ex.set_defaults(func=cmd_export)

    g = sub.add_parser("generate", help="generate a labelled motion from a text stream")
    g.add_argument("--text", required=True, help='"stand:2, walk forward:4, wave left hand:3" (seconds)')
    g.add_argument("--out", required=True, help="output .npz")
    g.add_argument("--seed", type=int, default=0)
    sampling_args(g)
    g.add_argument("--raw-heading", action="store_true",
                   help="leave out the model's per-text heading calibration, course hold and in-place "
                        "texts (textop.generator.heading)")  # fmt: skip
    g.add_argument("--model", default=None, help="model.pt (default: the bundled model)")
    g.add_argument(
        "--backend",
        default="onnx",
        choices=["torch", "onnx"],
        help="onnx (default: ~5x faster per primitive, exported once and cached) or torch",
    )
    g.add_argument("--threads", type=int, default=1)
    g.add_argument("--max-seconds", type=float, default=3600.0, help="longest schedule accepted (default 1 h)")
    g.set_defaults(func=cmd_generate)


def cmd_train(args) -> int:
    from textop.generator.config import get_preset
    from textop.generator.train import train
    from textop.overrides import apply_overrides

    if args.init and not args.resume:  # the init model's own config, then the overrides
        from textop.generator.model import MotionGenerator

        cfg = MotionGenerator.load(args.init).config
    else:
        cfg = get_preset(args.preset)
    if args.seed is not None:
        cfg.train.seed = args.seed
    if args.representation is not None:  # an override, so --resume refuses a different one
        args.set = [*args.set, f"data.representation={args.representation}"]
    try:
        apply_overrides(cfg, args.set)
    except ValueError as e:
        log.error("%s", e)
        return 2
    if not args.resume and not args.data:
        log.error("--data DIR is required (unless --resume)")
        return 2
    res = train(cfg, args.data, args.out, resume=args.resume, threads=args.threads, stop_after=args.steps,
                overrides=args.set, init=None if args.resume else args.init, init_stage=args.init_stage)  # fmt: skip
    log.info("stopped at stage %s step %d: %s", res.stage, res.step,
             {k: round(v, 5) for k, v in res.last_losses.items()})  # fmt: skip
    return 0


def cmd_label_takes(args) -> int:
    from pathlib import Path

    from textop.data.takes import write_labelled_takes
    from textop.motion.io import files_below

    files = []
    for s in args.sources:
        p = Path(s)
        files += files_below(p, ".npz") if p.is_dir() else [p]
    written = write_labelled_takes(files, args.out)
    log.info("wrote %d labelled motion(s) to %s", len(written), args.out)
    return 0 if written else 1


CORPUS_NOTE = (
    "The labelled G1 corpus of `textop data build --from ../shared/data --out data/corpus` (clips folder; the\n"
    "training mirrors them, mirroring the texts too): Bandai-Namco Research Motiondataset retargeted to the G1\n"
    "(CC BY-NC 4.0, content + style phrases such as `walk happily`, `wave right hand`), CMU mocap (credit\n"
    "mocap.cs.cmu.edu), LAFAN1-G1 by Unitree (CC BY-NC-ND 4.0, take names, still spans as `stand`), ASAP (MIT),\n"
    "PBHC (CC BY-NC 4.0) and the holosoma OMOMO sample; split by source file (10 % validation). Non-commercial\n"
    "terms apply to these weights; they are a model trained on the data, not a copy of it."
)


def cmd_bundle(args) -> int:
    from pathlib import Path

    from textop.generator.card import write_card
    from textop.generator.model import MotionGenerator, bundled_model_path

    run = Path(args.run)
    out = Path(args.out) if args.out else bundled_model_path().parent
    if args.checkpoint:
        from textop.generator.train import model_from_checkpoint

        model = model_from_checkpoint(args.checkpoint)
        log.info("%s: stage %s step %s", args.checkpoint, model.meta.get("stage"), model.meta.get("stage_step"))
    else:
        model = MotionGenerator.load(run / "model.pt")
    if model.meta.get("stage") != "done":
        log.warning("bundling a model whose training is not finished (stage %s)", model.meta.get("stage"))
    out.mkdir(parents=True, exist_ok=True)
    if args.data:  # (re)compute the rest pose from the training data
        from textop.data.primitives import build_datasets
        from textop.generator.stream import rest_history

        train_ds = build_datasets(args.data, model.config.data)[0]
        model.meta["rest_history"] = rest_history(train_ds)
    if model.representation.name == "ours":  # what `--symmetric` sampling needs
        from textop.generator.symmetry import add_latent_mirror

        add_latent_mirror(model, progress=True)
        if args.data:
            from textop.generator.heading import add_heading_bias

            add_heading_bias(model, train_ds, progress=True)
    model.save(out / "model.pt")
    card = write_card(run, out, args.data_note or CORPUS_NOTE)
    log.info("bundled %s (%.1f MB) with %s", out / "model.pt", (out / "model.pt").stat().st_size / 1e6, card)
    return 0


def cmd_calibrate(args) -> int:
    from pathlib import Path

    import numpy as np
    import torch

    from textop.data.primitives import build_datasets
    from textop.generator.heading import add_heading_bias, in_place_texts, require_calibratable
    from textop.generator.model import bundled_model_path

    model = _load_model(args.model)
    if model is None:
        return 1
    require_calibratable(model)  # before the data are read
    torch.set_num_threads(1)
    offsets = add_heading_bias(model, build_datasets(args.data, model.config.data)[0], progress=True)
    out = Path(args.out or args.model or bundled_model_path())
    model.save(out)
    deg = {t: float(np.degrees(v) * 50) for t, v in offsets.items()}
    worst = sorted(deg, key=lambda t: -abs(deg[t]))[:5]
    log.info("%d texts calibrated; largest offsets (deg/s): %s; %d done in place; saved %s", len(deg),
             ", ".join(f"{t} {deg[t]:+.1f}" for t in worst), len(in_place_texts(model)), out)  # fmt: skip
    return 0


def cmd_compose(args) -> int:
    from pathlib import Path

    import numpy as np
    import torch

    from textop.errors import UsageError
    from textop.generator.compose import compositions, parse_part, set_composition
    from textop.generator.heading import META_KEY, course_rates, fit_heading_bias
    from textop.generator.model import bundled_model_path

    if args.clear == bool(args.part):
        raise UsageError("give the text's parts (--part TEXT=WEIGHT, at least two) or --clear")
    model = _load_model(args.model)
    if model is None:
        return 1
    canon = set_composition(model, args.text, [parse_part(p) for p in args.part])
    fit = model.meta.get(META_KEY)
    if fit and fit.get("texts") is not None:  # the composed motion drifts as it does, not as the text did
        torch.set_num_threads(1)
        fit["texts"].update(fit_heading_bias(model, course_rates(model), texts=[canon], progress=True))
        log.info("heading offset of %r refitted: %+.2f deg/s", canon, np.degrees(fit["texts"][canon]) * 50)
    else:
        log.warning("the model has no heading calibration (textop gen calibrate); no offset fitted")
    out = Path(args.out or args.model or bundled_model_path())
    model.save(out)
    parts = compositions(model).get(canon)
    log.info("%r is sampled as %s; saved %s", canon,
             " + ".join(f"{w:.2f} {p!r}" for p, w in parts) if parts else "itself", out)  # fmt: skip
    return 0


def cmd_streams(args) -> int:
    from pathlib import Path

    import numpy as np
    import torch
    from tqdm import tqdm

    from textop.errors import UsageError
    from textop.generator.schedule import TEXT_SETS, generate_schedule, random_schedules
    from textop.generator.stream import StreamingGenerator
    from textop.motion.motion import save_motion

    model = _load_model(args.model)
    if model is None:
        return 1
    every_other = None
    name, _, extra = args.texts.partition("+")
    if name in TEXT_SETS and extra in ("", "moves"):
        texts, every_other = TEXT_SETS[name], TEXT_SETS["moves"] if extra else None
    elif args.texts == "all":
        texts = model.meta.get("texts") or []
    else:
        texts = [t.strip() for t in args.texts.split(";") if t.strip()]
    if not texts or args.count < 1 or args.commands < 1:
        raise UsageError("--texts must name at least one text, --count and --commands must be >= 1")
    torch.set_num_threads(1)
    schedules = random_schedules(args.count, texts, np.random.default_rng(args.seed), commands=args.commands,
                                 every_other=every_other)  # fmt: skip
    kept = 0
    for i, sched in enumerate(tqdm(schedules, desc="streams", unit="stream")):
        m, _ = generate_schedule(StreamingGenerator(model, seed=args.seed_base + i), sched)
        if m.root_pos[:, 2].min() < args.min_pelvis:
            continue
        save_motion(m, Path(args.out) / f"gen_{i:03d}.npz")
        kept += 1
    log.info("kept %d of %d streams (pelvis >= %.2f m) in %s", kept, args.count, args.min_pelvis, args.out)
    return 0


def _load_model(path):
    from textop.generator.model import GeneratorFileError, MotionGenerator, bundled_model_path

    try:
        return MotionGenerator.load(path or bundled_model_path())
    except GeneratorFileError as e:
        log.error("%s%s", e, "" if path else " (train one with `textop gen train` and pass --model)")
        return None


def cmd_export(args) -> int:
    import tempfile
    from pathlib import Path

    from textop.generator.export import export_sampler, quantize_sampler

    model = _load_model(args.model)
    if model is None:
        return 1
    if args.int8:
        with tempfile.TemporaryDirectory() as tmp:
            quantize_sampler(model, export_sampler(model, Path(tmp) / "fp32.onnx"), args.out)
    else:
        export_sampler(model, args.out)
    log.info("wrote %s", args.out)
    return 0


def cmd_generate(args) -> int:
    import torch

    from textop.generator.schedule import TextScheduleError, generate_schedule, parse_schedule
    from textop.generator.stream import StreamingGenerator
    from textop.motion.motion import save_motion

    torch.set_num_threads(max(1, args.threads))
    try:
        schedule = parse_schedule(args.text, max_seconds=args.max_seconds)
    except TextScheduleError as e:
        log.error("%s", e)
        return 2
    model = _load_model(args.model)
    if model is None:
        return 1
    try:
        gen = StreamingGenerator(model, seed=args.seed, backend=args.backend, heading_calibration=not args.raw_heading,
                                 **sampling_options(args))  # fmt: skip
    except ValueError as e:
        log.error("%s", e)
        return 2
    vocab = gen.vocabulary
    for text in dict.fromkeys(t for t, _ in schedule) if vocab else ():
        u = vocab.understand(text)
        if not u.understood:
            why = "" if u.unsupported else f" (below {vocab.threshold:.2f})"
            log.warning("%s: not understood%s; the model will make something of it anyway", u.describe(), why)
        elif u.known != text:
            log.info("%s", u.describe())
    motion, timing = generate_schedule(gen, schedule)
    save_motion(motion, args.out)
    log.info("wrote %s: %d frames (%.1f s), %s; %.2f ms per primitive", args.out, motion.num_frames,
             motion.duration, ", ".join(f"{t!r} {e - s} frames" for s, e, t in motion.labels), timing)  # fmt: skip
    return 0

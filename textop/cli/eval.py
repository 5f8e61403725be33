"""`textop eval ...`: train the text-motion evaluator; the paper's tables as a report."""

from __future__ import annotations

import json
import logging

log = logging.getLogger("textop.eval")


def register(sub) -> None:
    p = sub.add_parser("eval", help="evaluation: evaluator training, metrics, reports")
    esub = p.add_subparsers(dest="eval_command", metavar="ACTION", required=True)
    tr = esub.add_parser("train-evaluator", help="train the TMR-style text-motion evaluator on a labelled corpus")
    tr.add_argument("--data", required=True, help="folder of labelled textop .npz motions (e.g. data/corpus)")
    tr.add_argument("--out", required=True, help="output folder (evaluator.pt, metrics.json)")
    tr.add_argument("--steps", type=int, default=None, help="training steps (default: the config's)")
    tr.add_argument("--val-fraction", type=float, default=0.15, help="share of source files held out")
    tr.add_argument("--seed", type=int, default=0)
    tr.set_defaults(func=cmd_train_evaluator)
    rp = esub.add_parser("report", help="generation, representation-ablation and tracking tables (Markdown + HTML)")
    rp.add_argument("--out", required=True, help="report folder, e.g. reports/NAME")
    rp.add_argument(
        "--data",
        default=None,
        help="labelled .npz motions (default: data/corpus/clips, built from ../shared on first use)",
    )
    rp.add_argument("--generator", default=None, help="generator model.pt (default: the bundled one)")
    rp.add_argument("--evaluator", default=None, help="evaluator.pt or folder (default: the bundled one)")
    rp.add_argument("--policy", default=None, help="tracker policy.onnx (default: the bundled one)")
    rp.add_argument(
        "--controller",
        default="tracker,hybrid",
        help="controllers with a tracking row: tracker, hybrid, auto or a comma list (default: both)",
    )
    rp.add_argument(
        "--ablation",
        action="append",
        default=None,
        metavar="NAME=MODEL.pt",
        help="another generator for the representation table (repeatable; default: the bundled ablation models; "
        "'none': no ablation rows)",
    )
    rp.add_argument("--replications", type=int, default=3, help="seeds per number (mean ± 95 %% CI)")
    rp.add_argument("--seed", type=int, default=0)
    rp.add_argument("--max-segments", type=int, default=64, help="validation segments / transitions per seed")
    rp.add_argument("--window", type=float, default=10.0, help="seconds per dataset tracking window")
    rp.add_argument("--max-windows", type=int, default=32, help="dataset tracking windows (spread over categories)")
    rp.add_argument("--stream-seconds", type=float, default=20.0, help="length of each generated text stream")
    rp.add_argument("--streams", type=int, default=8, help="generated text streams per seed")
    rp.add_argument("--threads", type=int, default=2)
    rp.add_argument("--vocabulary", default=None, metavar="FILE",
                    help="behaviour<TAB>phrase file for the executed-commands table (default: "
                         "bench/vocabulary_heldout.tsv of the checkout; 'none': no such table)")  # fmt: skip
    rp.add_argument("--quick", action="store_true",
                    help="the same tables from less: 1 replication, 16 segments, 8 windows, 2 streams, no ablation "
                         "rows (a few minutes instead of 20-30)")  # fmt: skip
    rp.set_defaults(func=cmd_report)


def _controllers(text: str) -> tuple[str, ...]:
    from textop.runtime.controller import resolve_controller

    names = [n.strip() for n in text.split(",") if n.strip()]
    return tuple(dict.fromkeys(resolve_controller(n) if n == "auto" else n for n in names))


def cmd_report(args) -> int:
    from textop.eval.report import ReportConfig, run_report

    if args.quick:
        args.replications, args.max_segments, args.max_windows, args.streams = 1, 16, 8, 2
        args.ablation = args.ablation or ["none"]
    cfg = ReportConfig(out=args.out, data=args.data, generator=args.generator, evaluator=args.evaluator,
                       policy=args.policy, controllers=_controllers(args.controller),
                       ablation=[] if args.ablation == ["none"] else args.ablation,
                       replications=args.replications, seed=args.seed,
                       max_segments=args.max_segments, window_s=args.window, max_windows=args.max_windows,
                       stream_s=args.stream_seconds, streams=args.streams, threads=args.threads,
                       vocabulary="" if args.vocabulary == "none" else args.vocabulary)  # fmt: skip
    if cfg.replications < 1 or cfg.streams < 1 or cfg.max_segments < 2:
        log.error("--replications and --streams must be >= 1, --max-segments >= 2")
        return 2
    page = run_report(cfg)
    log.info("open %s", page)
    return 0


def cmd_train_evaluator(args) -> int:
    import torch

    from textop.data.primitives import load_motion_folder, split_by_source
    from textop.eval.evaluator import EvaluatorConfig, make_pairs, train_evaluator

    torch.manual_seed(args.seed)
    motions = [m for m in load_motion_folder(args.data) if m.labels]
    if not motions:
        log.error("no labelled motions in %s: the evaluator needs text labels", args.data)
        return 1
    cfg = EvaluatorConfig(seed=args.seed)
    if args.steps:
        cfg.steps = args.steps
    train_m, val_m = split_by_source(motions, args.val_fraction)
    train = make_pairs(train_m, cfg.max_frames, cfg.min_frames)
    val = make_pairs(val_m, cfg.max_frames, cfg.min_frames)
    log.info("%d train pairs (%d texts), %d val pairs", len(train), len(set(train.texts)), len(val))
    metrics = train_evaluator(train, val, cfg, args.out)
    log.info("validation retrieval (real motion vs real text): %s", json.dumps(metrics["val"]))
    return 0

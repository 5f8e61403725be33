"""`textop eval ...`: train the text-motion evaluator (reports to come)."""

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


def cmd_train_evaluator(args) -> int:
    import torch

    from textop.data.primitives import load_motion_folder, split_by_source
    from textop.eval.evaluator import EvaluatorConfig, make_pairs, train_evaluator
    from textop.motion.motion import MotionError

    torch.manual_seed(args.seed)
    try:
        motions = [m for m in load_motion_folder(args.data) if m.labels]
    except MotionError as e:
        log.error("%s", e)
        return 1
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

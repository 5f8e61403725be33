"""`textop track ...`: train, export, eval and filter the universal motion tracker."""

from __future__ import annotations

import json
import logging
from pathlib import Path

log = logging.getLogger("textop.track")


def register(sub) -> None:
    p = sub.add_parser("track", help="train, export and evaluate the motion tracking policy")
    tsub = p.add_subparsers(dest="track_command", metavar="ACTION", required=True)

    tr = tsub.add_parser("train", help="PPO training in the MuJoCo tracking env")
    tr.add_argument("--preset", default="cpu", choices=["cpu", "paper", "filter"])
    tr.add_argument("--motions", required=True, nargs="+", help="motion files or directories (50 Hz)")
    tr.add_argument("--out", required=True, help="run folder, e.g. runs/NAME")
    tr.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    tr.add_argument("--iterations", type=int, default=None, help="iterations to run now (default: to the preset max)")
    tr.add_argument("--num-envs", type=int, default=None, help="override the preset's env count (new runs)")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--threads", type=int, default=None, help="torch threads (default: preset)")
    tr.add_argument("--device", default=None, help="PPO device, e.g. cuda (envs stay on CPU MuJoCo); torchrun ok")
    tr.add_argument("--no-progress", action="store_true", help="no progress bar (log files)")
    tr.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a config field of a new run, e.g. env.assist.decay_iterations=300")  # fmt: skip
    tr.add_argument("--init", default=None, help="start a new run from this checkpoint .pt (fine-tuning)")
    tr.add_argument("--bootstrap", default="none", choices=["none", "residual"],
                    help="residual: learn a correction on top of the locomotion-backed (hybrid) controller, "
                         "which walks and balances from the first step (new runs; none: from scratch, as the "
                         "paper)")  # fmt: skip
    tr.add_argument(
        "--eval-motions",
        nargs="+",
        default=None,
        metavar="PATH",
        help="every --eval-every iterations, log Succ and MPJPE (DR on) on windows of these motions",
    )
    tr.add_argument("--init-from", default=None, choices=["wbt"],
                    help="wbt: a new run's actor is holosoma's whole-body tracking policy (its 154-d input by the "
                         "deploy contract, its action rule), fine-tuned by PPO with a fresh critic "
                         "(new runs)")  # fmt: skip
    tr.add_argument("--skill-eval", default=None, metavar="CORPUS",
                    help="every --eval-every iterations, log Succ and MPJPE (DR on) per skill (bow, squat, kick, jump, "
                         "walk, run) on fixed clips picked once from this corpus (data/corpus) and kept in the run "
                         "folder; a resumed run that has them needs no corpus: pass --skill-eval saved")  # fmt: skip
    tr.add_argument("--skill-clips", type=int, default=2, help="clips per skill for --skill-eval")
    tr.add_argument("--eval-every", type=int, default=50, help="iterations between those evaluations")
    tr.add_argument("--eval-windows", type=int, default=24, help="10-s windows drawn from --eval-motions")
    tr.set_defaults(func=cmd_train)

    ex = tsub.add_parser("export", help="export a run's policy, or the hybrid or wbt controller, to one ONNX file")
    ex.add_argument("run", nargs="?", default=None, help="run folder or checkpoint .pt (the tracker)")
    ex.add_argument(
        "--controller",
        default="tracker",
        choices=["tracker", "hybrid", "wbt"],
        help="hybrid: the locomotion-backed controller with its prior embedded; wbt: the pretrained whole-body "
        "tracking policy with its observation building (no run needed for either)",
    )
    ex.add_argument("--out", required=True, help="policy.onnx")
    ex.add_argument("--int8", action="store_true", help="dynamically quantised weights (for the paper-size MLP)")
    ex.set_defaults(func=cmd_export)

    fl = tsub.add_parser("filter", help="drop motions a privileged tracker cannot follow (the paper's filtering)")
    fl.add_argument("--policy", required=True, help="ONNX export of a run trained with --preset filter")
    fl.add_argument("--motions", required=True, nargs="+", help="motion files or directories")
    fl.add_argument("--out", required=True, help="folder for kept.txt, dropped.csv, filter_report.json")
    fl.add_argument("--max-fail", type=float, default=0.05, help="largest relaxed failure rate kept")
    fl.add_argument("--stride", type=float, default=2.0, help="seconds between relaxed episode starts")
    fl.add_argument("--seed", type=int, default=0)
    fl.set_defaults(func=cmd_filter)

    cu = tsub.add_parser("curves", help="draw a run's training curves (reward, episode length, success) as PNG")
    cu.add_argument("run", nargs="+", help="run folder(s): several are drawn together (e.g. bootstrapped vs scratch)")
    cu.add_argument("--out", required=True, help="curves.png")
    cu.set_defaults(func=cmd_curves)

    bd = tsub.add_parser("bundle", help="export a run into textop/assets/tracker with curves and a model card")
    bd.add_argument("run", help="run folder")
    bd.add_argument("--out", default=None, help="folder (default: the package's bundled-policy folder)")
    bd.add_argument("--eval", nargs="*", default=[], help="report.json files from `textop track eval` for the card")
    bd.add_argument("--data-note", default="", help="what the motions are, their source and license")
    bd.set_defaults(func=cmd_bundle)
    pr = tsub.add_parser("probe", help="a policy (or checkpoint) through the whole runtime on a text script, per seed")
    pr.add_argument("policy", help="policy.onnx, a tracker checkpoint .pt (exported first), 'hybrid' or 'wbt'")
    pr.add_argument("--script", default="stand:6, wave right hand:8, raise up left hand:8, wave both hands:8")
    pr.add_argument("--seeds", default="0,1,2", help="comma list")
    pr.add_argument("--model", default=None, help="generator model.pt (default: bundled)")
    pr.add_argument("--out", default="runs/probe", help="folder for the recordings")
    pr.set_defaults(func=cmd_probe)

    ev = tsub.add_parser("eval", help="run controllers in MuJoCo on motions; the paper's tracking metrics")
    ev.add_argument("--controller", default="tracker",
                    help="tracker, hybrid, wbt, auto, or a comma list (a row each, same clips)")  # fmt: skip
    ev.add_argument("--policy", default=None,
                    help="tracker policy.onnx (default: the bundled one); a wbt-format file (a fine-tuned run's "
                         "export) is also the wbt row's policy")  # fmt: skip
    ev.add_argument("--streams", type=int, default=0,
                    help="also evaluate this many text streams generated by the bundled generator (texts drawn from "
                         "its training texts, 2-5 s each)")  # fmt: skip
    ev.add_argument("--stream-seconds", type=float, default=20.0, help="length of each generated stream")
    ev.add_argument("--loco-prior", default="ppo", choices=["ppo", "fastsac"], help="the hybrid's walking policy")
    ev.add_argument(
        "--rank",
        action="store_true",
        help="write the ranking that --controller auto reads (textop/assets/controllers/ranking.json)",
    )
    ev.add_argument("--motions", nargs="+", default=None, help="motion files or directories")
    ev.add_argument("--stand", type=float, default=None, help="also evaluate standing still for this many seconds")
    ev.add_argument("--dr", default="off", choices=["on", "off"], help="domain randomisation and pushes")
    ev.add_argument("--window", type=float, default=None, help="cut clips into windows of this many seconds")
    ev.add_argument("--video", default=None, help="render the first clip with the reference ghost to this mp4")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--out", required=True, help="report.json")
    ev.set_defaults(func=cmd_eval)


def cmd_train(args) -> int:
    from textop.overrides import apply_overrides
    from textop.tracker.config import bootstrap_residual, finetune_wbt, preset
    from textop.tracker.train import train

    cfg = None
    if not args.resume:
        cfg = preset(args.preset)
        if args.bootstrap == "residual" and args.init_from:
            raise ValueError("--bootstrap residual and --init-from wbt are different starts; choose one")
        if args.bootstrap == "residual":
            bootstrap_residual(cfg)
        if args.init_from == "wbt":
            finetune_wbt(cfg)
        cfg.seed = args.seed
        if args.num_envs:
            cfg.env.num_envs = args.num_envs
        if args.threads:
            cfg.torch_threads = args.threads
        if args.device:
            cfg.device = args.device
    if cfg is not None:
        apply_overrides(cfg, args.set)
    from textop.tracker.train import PeriodicEval

    evaluator = PeriodicEval(args.eval_motions, args.eval_every, max_windows=args.eval_windows) \
        if args.eval_motions else None  # fmt: skip
    if args.skill_eval:
        if evaluator is not None:
            raise ValueError("--eval-motions and --skill-eval are two evaluations; choose one")
        from textop.tracker.skills import SkillEval

        corpus = None if args.skill_eval == "saved" else args.skill_eval
        evaluator = SkillEval.for_run(args.out, corpus, args.eval_every, per_skill=args.skill_clips)
    ckpt = train(args.motions, args.out, cfg, resume=args.resume, iterations=args.iterations,
                 progress=not args.no_progress, init=args.init, evaluator=evaluator)  # fmt: skip
    log.info("last checkpoint: %s", ckpt)
    return 0


def cmd_export(args) -> int:

    if args.controller in ("hybrid", "wbt"):
        if args.run or args.int8:
            raise ValueError(f"--controller {args.controller} takes no run folder and no --int8 (its policy ships "
                             "as is)")  # fmt: skip
        if args.controller == "hybrid":
            from textop.tracker.hybrid_export import export_hybrid

            out = export_hybrid(args.out)
        else:
            from textop.tracker.wbt_export import export_wbt

            out = export_wbt(args.out)
    else:
        from textop.tracker.export import export_onnx

        if not args.run:
            raise ValueError("give the run folder or checkpoint to export (or --controller hybrid or wbt)")
        out = export_onnx(args.run, args.out, int8=args.int8)
    log.info("wrote %s", out)
    return 0


def cmd_bundle(args) -> int:
    from textop.bundled import ASSETS
    from textop.tracker.card import bundle

    card = bundle(args.run, args.out or ASSETS / "tracker", [Path(p) for p in args.eval], args.data_note)
    log.info("bundled %s", card.parent / "policy.onnx")
    return 0


def cmd_eval(args) -> int:
    from textop.control.hybrid import HybridConfig
    from textop.motion.motion import atomic_write
    from textop.runtime.controller import resolve_controller
    from textop.tracker.evaluate import evaluate

    names = [n.strip() for n in args.controller.split(",") if n.strip()]
    names = list(dict.fromkeys(resolve_controller(n, None) if n == "auto" else n for n in names))
    streams = []
    if args.streams:
        from textop.generator.model import MotionGenerator, bundled_model_path
        from textop.generator.schedule import random_text_streams

        log.info("generating %d text streams of %g s with the bundled generator", args.streams, args.stream_seconds)
        streams = random_text_streams(MotionGenerator.load(bundled_model_path()), args.streams, args.stream_seconds,
                                      seed=args.seed)  # fmt: skip
    reports = {}
    for name in names:
        reports[name] = evaluate(args.policy, args.motions, dr=args.dr == "on", window_s=args.window,
                                 video=args.video, seed=args.seed, stand_s=args.stand, controller=name, clips=streams,
                                 hybrid=HybridConfig(prior=args.loco_prior))  # fmt: skip
    report = reports[names[0]] if len(names) == 1 else {"controllers": reports}
    atomic_write(args.out, lambda tmp: Path(tmp).write_text(json.dumps(report, indent=1)))
    for name, rep in reports.items():
        o = rep["overall"]
        log.info("%-8s Succ %.3f  g-MPJPE %.1f  MPJPE %.1f  E_acc %.2f  E_vel %.2f  falls %d / %d clips", name,
                 o["succ"], o["g_mpjpe"], o["mpjpe"], o["e_acc"], o["e_vel"], o["falls"], o["clips"])  # fmt: skip
    log.info("report -> %s", args.out)
    if args.rank:
        from textop.runtime.controller import write_ranking

        log.info("ranking -> %s", write_ranking(reports, args))
    return 0


def cmd_probe(args) -> int:
    """Falls and the per-command table (wrist heights, travel, arm error) of `textop run` per seed."""
    from textop.runtime.app import RunOptions, Session
    from textop.runtime.replay import command_table

    out = Path(args.out)
    policy, controller = args.policy, "tracker"
    if policy in ("hybrid", "wbt"):
        policy, controller = None, policy
    elif policy.endswith(".pt"):
        from textop.tracker.export import export_onnx

        policy = str(export_onnx(policy, out / (Path(policy).stem + ".onnx")))
    falls = 0
    for seed in [int(s) for s in args.seeds.split(",")]:
        rec = out / f"{Path(args.policy).stem}_{seed}"
        opts = RunOptions(script=args.script, realtime=False, headless=True, physics="on", seed=seed,
                          policy=policy, controller=controller, model=args.model, record=str(rec))  # fmt: skip
        summary = Session(opts).run()
        trips = [t for t in summary["safety_trips"] if t["reason"] == "fall"]
        falls += bool(trips)
        log.info("seed %d: %s, min pelvis %.2f m", seed, f"fall at {trips[0]['time']:.1f} s" if trips else "no fall",
                 summary["min_pelvis_height_m"])  # fmt: skip
        for r in command_table(rec):
            log.info("  %5.1f s %-24s wrists %s -> %s  travel %.2f -> %.2f m  arm error %.3f rad", r["start_s"],
                     r["text"][:24], r["ref_wrist_z"], r["robot_wrist_z"], r["ref_travel_m"], r["robot_travel_m"],
                     r["arm_error_rad"])  # fmt: skip
    log.info("%s: %d fall(s) in %d run(s); recordings in %s", args.policy, falls, len(args.seeds.split(",")), out)
    return 0


def cmd_filter(args) -> int:
    from textop.tracker.filter import filter_motions

    rep = filter_motions(args.policy, args.motions, args.out, max_fail=args.max_fail, stride_s=args.stride,
                         seed=args.seed)  # fmt: skip
    log.info("kept %d of %d motions (%d dropped) -> %s", rep["kept"], rep["motions"], rep["dropped"], args.out)
    return 0


def cmd_curves(args) -> int:
    from textop.tracker.curves import plot_curves

    out = plot_curves(args.run, args.out)
    log.info("wrote %s", out)
    return 0

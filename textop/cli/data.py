"""`textop data build|report|settle`: the text-labelled G1 corpus, its HTML report, settle clips."""

from __future__ import annotations

import json
import logging

log = logging.getLogger("textop.data")


def register(sub) -> None:
    p = sub.add_parser("data", help="build the labelled G1 corpus and report on it")
    dsub = p.add_subparsers(dest="data_command", metavar="ACTION", required=True)

    b = dsub.add_parser("build", help="import + retarget + label + mirror + segment everything usable")
    b.add_argument("--from", dest="src", required=True, help="shared data folder (e.g. ../shared/data)")
    b.add_argument("--out", required=True, help="corpus folder (e.g. data/corpus)")
    b.add_argument("--no-mirror", action="store_true", help="skip mirrored copies")
    b.add_argument("--force", action="store_true", help="ignore the cache and redo everything")
    b.add_argument("--groups", default=None, help="comma list of source groups (bandai,cmu,lafan1,asap,pbhc,holosoma)")
    b.add_argument("--limit", type=int, default=0, help="at most N files per group (quick tries)")
    b.set_defaults(func=cmd_build)

    r = dsub.add_parser("report", help="HTML report: label histogram, lengths, quality table, thumbnails")
    r.add_argument("corpus")
    r.add_argument("--out", required=True, help="report.html")
    r.add_argument("--gifs", type=int, default=4, help="number of side-by-side human/G1 animations")
    r.add_argument(
        "--compare",
        default=None,
        metavar="CORPUS",
        help="another build (e.g. before a retargeting change): its foot figures per source side by side",
    )
    r.set_defaults(func=cmd_report)

    st = dsub.add_parser("settle", help="'stand' clips easing from the G1 default pose into real standing")
    st.add_argument("corpus", help="folder of corpus clips (e.g. data/corpus/clips)")
    st.add_argument("--out", required=True, help="folder for settle_NN.npz (add it to the training data)")
    st.add_argument("--count", type=int, default=30)
    st.set_defaults(func=cmd_settle)

    sp = dsub.add_parser("standable", help="motions projected to standable poses (feet flat, CoM over them) as the "
                         "hand-over gives them to the whole-body policy: fine-tuning data")
    sp.add_argument("motions", nargs="+", help="motion .npz files")
    sp.add_argument("--out", required=True, help="folder for the projected files (same names)")
    sp.set_defaults(func=cmd_standable)


def cmd_build(args) -> int:
    from textop.data.corpus import BuildConfig, build_corpus

    cfg = BuildConfig(mirror=not args.no_mirror, limit=args.limit)
    if args.groups:
        cfg.groups = tuple(g.strip() for g in args.groups.split(",") if g.strip())
    summary = build_corpus(args.src, args.out, cfg, force=args.force)
    log.info(
        "%d clips, %.2f h (%.2f h with mirror), %d tracker segments, %d labels; %d/%d files rebuilt in %.1f s",
        summary["clips"], summary["hours"], summary["hours_with_mirror"], summary["tracker_segments"],
        summary["labels"], summary["files_rebuilt"], summary["files"], summary["build_seconds"],
    )  # fmt: skip
    for text, hours in list(summary["label_hours"].items())[:15]:
        log.info("  %7.3f h  %s", hours, text)
    if summary["errors"]:
        log.error("%d file(s) failed: %s", len(summary["errors"]), json.dumps(summary["errors"])[:500])
        return 1
    return 0


def cmd_report(args) -> int:
    from textop.data.report import write_report

    path = write_report(args.corpus, args.out, gifs=args.gifs, compare=args.compare)
    log.info("wrote %s", path)
    return 0


def cmd_settle(args) -> int:
    from pathlib import Path

    from textop.data.primitives import load_motion_folder
    from textop.data.settle import SettleConfig, settle_clips
    from textop.motion.motion import save_motion

    clips = settle_clips(load_motion_folder(args.corpus), SettleConfig(count=args.count))
    for i, clip in enumerate(clips):
        save_motion(clip, Path(args.out) / f"settle_{i:02d}.npz")
    log.info("wrote %d settle clips to %s", len(clips), args.out)
    return 0


def cmd_standable(args) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from textop.control.standable import project_motion
    from textop.motion.motion import load_motion, save_motion

    out = Path(args.out)
    motions = [(Path(p), load_motion(p)) for p in args.motions]  # every file read (and checked) before any is written
    with tqdm(total=sum(m.num_frames for _, m in motions), unit="frame", desc="standable") as bar:
        for path, motion in motions:
            save_motion(project_motion(motion, progress=lambda _: bar.update()), out / path.name)
    log.info("wrote %d projected motions to %s", len(motions), out)
    return 0

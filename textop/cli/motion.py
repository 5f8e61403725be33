"""`textop motion ...`: import, export, info, render."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

log = logging.getLogger("textop.motion")


def register(sub) -> None:
    p = sub.add_parser("motion", help="import, export, inspect and render G1 motions")
    msub = p.add_subparsers(dest="motion_command", metavar="ACTION", required=True)

    imp = msub.add_parser("import", help="convert G1 motion files (csv/pkl/npz, .gz ok) to textop .npz at 50 Hz")
    imp.add_argument("sources", nargs="+", help="files or directories")
    imp.add_argument("--out", required=True, help="output directory")
    imp.add_argument("--format", default="auto", choices=["auto", "csv", "pkl", "beyondmimic", "textop"])
    imp.add_argument("--quat", default="auto", choices=["auto", "xyzw", "wxyz"], help="root quaternion order")
    imp.add_argument("--fps-in", type=float, default=None, help="source frame rate (default: file's or 30)")
    imp.set_defaults(func=cmd_import)

    exp = msub.add_parser("export", help="write a textop motion as BeyondMimic npz or G1 csv")
    exp.add_argument("file")
    exp.add_argument("--format", required=True, choices=["beyondmimic", "csv"])
    exp.add_argument("--out", required=True)
    exp.add_argument("--fps", type=float, default=None, help="csv frame rate (default 30, the G1 CSV convention)")
    exp.set_defaults(func=cmd_export)

    info = msub.add_parser("info", help="frames, fps, duration, distance, contacts, labels")
    info.add_argument("file")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=cmd_info)

    ren = msub.add_parser("render", help="render a motion offscreen to .mp4 or .gif")
    ren.add_argument("file")
    ren.add_argument("--out", required=True, help="clip.mp4 or clip.gif")
    ren.add_argument("--width", type=int, default=640)
    ren.add_argument("--height", type=int, default=480)
    ren.add_argument("--fps", type=float, default=25.0, help="video frame rate")
    ren.add_argument("--start", type=float, default=0.0, help="start time (s)")
    ren.add_argument("--duration", type=float, default=None, help="seconds to render (default: all)")
    ren.set_defaults(func=cmd_render)


def cmd_import(args) -> int:
    from textop.motion.io import import_motions

    t0 = time.perf_counter()
    report = import_motions(args.sources, args.out, fmt=args.format, quat=args.quat, fps_in=args.fps_in)
    dt = time.perf_counter() - t0
    if report.written:
        log.info("imported %d motion(s), %d frames at 50 Hz into %s in %.1f s (%.0f frames/s)", len(report.written),
                 report.frames, args.out, dt, report.frames / max(dt, 1e-9))  # fmt: skip
    else:
        log.info("imported nothing (%s not created)", args.out)
    for err in report.errors:
        log.error("failed: %s", err)
    return 1 if report.errors else 0


def cmd_export(args) -> int:
    from textop.motion.io import export_motion
    from textop.motion.motion import load_motion

    out = export_motion(load_motion(args.file), args.format, args.out, fps=args.fps)
    log.info("wrote %s", out)
    return 0


def motion_info(motion) -> dict:
    import numpy as np

    from textop.motion.contacts import true_contacts

    step = np.linalg.norm(np.diff(motion.root_pos[:, :2], axis=0), axis=1)
    feet = true_contacts(motion.root_pos, motion.root_quat, motion.dof_pos, motion.fps)
    return {
        "source": motion.source,
        "frames": motion.num_frames,
        "fps": motion.fps,
        "duration_s": round(motion.duration, 3),
        "distance_m": round(float(step.sum()), 3),
        "net_displacement_m": round(float(np.linalg.norm(motion.root_pos[-1, :2] - motion.root_pos[0, :2])), 3),
        "root_height_m": {
            "min": round(float(motion.root_pos[:, 2].min()), 3),
            "max": round(float(motion.root_pos[:, 2].max()), 3),
        },  # fmt: skip
        "contact_ratio": {  # true contact (slow and low), not the feature's looser channel
            "left": round(float(feet[:, 0].mean()), 3),
            "right": round(float(feet[:, 1].mean()), 3),
        },  # fmt: skip
        "labels": [{"start": s, "end": e, "text": t} for s, e, t in motion.labels],
    }


def cmd_info(args) -> int:
    from textop.motion.io import detect_format, read_motions
    from textop.motion.motion import load_motion

    path = Path(args.file)
    if detect_format(path) == "textop":
        motion = load_motion(path)
    else:  # any importable file, as `motion import` would read it (at 50 Hz)
        motion = read_motions(path)[0][1]
    info = motion_info(motion)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    lines = [
        f"file        {args.file}",
        f"source      {info['source']}",
        f"frames      {info['frames']} at {info['fps']:g} fps ({info['duration_s']:.2f} s)",
        f"distance    {info['distance_m']:.2f} m travelled, {info['net_displacement_m']:.2f} m net",
        f"root height {info['root_height_m']['min']:.2f} .. {info['root_height_m']['max']:.2f} m",
        f"contacts    left {info['contact_ratio']['left']:.0%}, right {info['contact_ratio']['right']:.0%}",
        f"labels      {len(info['labels'])}",
    ]
    lines += [f"  [{lab['start']:>6}, {lab['end']:>6})  {lab['text']}" for lab in info["labels"]]
    print("\n".join(lines))
    return 0


def cmd_render(args) -> int:
    from textop.motion.motion import MotionError, load_motion
    from textop.motion.render import render_motion

    motion = load_motion(args.file)
    start = int(round(args.start * motion.fps))
    end = motion.num_frames if args.duration is None else start + int(round(args.duration * motion.fps))
    if start >= motion.num_frames - 1:
        raise MotionError(f"--start {args.start} s is past the end ({motion.duration:.2f} s)")
    motion = motion.slice(start, min(end, motion.num_frames))
    t0 = time.perf_counter()
    out = render_motion(motion, Path(args.out), args.width, args.height, fps=args.fps)
    dt = time.perf_counter() - t0
    n = len(range(0, motion.num_frames, max(1, int(round(motion.fps / args.fps)))))
    log.info("wrote %s (%d frames in %.1f s, %.1f frames/s)", out, n, dt, n / dt)
    return 0

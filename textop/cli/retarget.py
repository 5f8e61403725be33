"""`textop retarget SRC... --out DIR`: human mocap (BVH, ASF/AMC, SMPL npz, PHC pkl) -> G1 motions at 50 Hz."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

log = logging.getLogger("textop.retarget")


def register(sub) -> None:
    p = sub.add_parser("retarget", help="retarget human mocap to the G1 (IK with mink), with a quality report")
    p.add_argument("sources", nargs="+", help="files or directories (.bvh, .amc, .npz, .pkl; .gz ok)")
    p.add_argument("--out", required=True, help="output directory for .npz motions and quality.json")
    p.add_argument("--skeleton", default="auto", choices=["auto", "bandai", "cmu", "smpl"])
    p.add_argument("--up", default="auto", choices=["auto", "y", "z"], help="BVH up axis")
    p.add_argument("--unit", default="auto", choices=["auto", "m", "cm", "mm", "inch"], help="BVH length unit")
    p.add_argument("--smpl-dir", default=None, help="folder with SMPL model files (for AMASS npz)")
    p.set_defaults(func=cmd_retarget)


def find_human_sources(sources) -> list[Path]:
    from textop.retarget.readers import HUMAN_SUFFIXES
    from textop.retarget.skeleton import base_suffix

    files = []
    for s in sources:
        p = Path(s)
        if p.is_dir():
            files += sorted(f for f in p.rglob("*") if f.is_file() and base_suffix(f) in HUMAN_SUFFIXES)
        elif p.is_file():
            files.append(p)
        else:
            raise FileNotFoundError(f"no such file or directory: {p}")
    return files


def cmd_retarget(args) -> int:
    from tqdm import tqdm

    from textop.motion.motion import save_motion
    from textop.retarget.pipeline import RetargetConfig, retarget_file
    from textop.retarget.skeleton import SkeletonError

    files = find_human_sources(args.sources)
    if not files:
        log.error("no human motion files in %s", " ".join(args.sources))
        return 1
    out = Path(args.out)
    cfg = RetargetConfig(skeleton=args.skeleton)
    report, errors, frames = [], 0, 0
    t0 = time.perf_counter()
    for f in tqdm(files, desc="retarget", unit="file"):
        try:
            results = retarget_file(f, cfg, up=args.up, unit=args.unit, smpl_dir=args.smpl_dir)
        except (SkeletonError, ValueError, OSError) as e:
            log.error("%s: %s", f, e)
            errors += 1
            continue
        for r in results:
            save_motion(r.motion, out / f"{r.name}.npz")
            frames += r.motion.num_frames
            report.append({"clip": r.name, "source": str(f), **r.quality.as_dict()})
    out.mkdir(parents=True, exist_ok=True)
    (out / "quality.json").write_text(json.dumps(report, indent=1))
    dt = time.perf_counter() - t0
    for row in report:
        log.info(
            "%-40s %6d frames  swing clearance %.1f cm  skate %.2f cm/s  penetration %.2f cm  limits %d  EE %.1f cm",
            row["clip"], row["frames"], row["swing_clearance_cm"], row["foot_skating_cm_s"], row["penetration_cm"],
            row["limit_violations"], row["ee_error_cm"],
        )  # fmt: skip
    log.info(
        "%d clip(s), %d frames in %.1f s (%.0f frames/s) -> %s", len(report), frames, dt, frames / max(dt, 1e-9), out
    )
    return 1 if errors else 0

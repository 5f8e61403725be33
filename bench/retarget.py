"""Retarget every Bandai-Namco BVH and CMU AMC clip of the shared data; print quality and frames/s.

Usage: .venv/bin/python bench/retarget.py [--data ../shared/data] [--limit N] [--json out.json]
Rows "<source>-walk" are the walking/running clips (feet swinging >= 25 % of the frames).
Frames/s counts output frames (50 Hz) per second of wall time for read + targets + IK + checks.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--data",
        default=os.environ.get("TEXTOP_SHARED_DATA", str(Path(__file__).resolve().parents[2] / "shared" / "data")),
    )
    ap.add_argument("--limit", type=int, default=0, help="clips per source (0: all)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    from textop.retarget.pipeline import retarget_file

    data = Path(args.data)
    sources = {
        "bandai": sorted((data / "human_bvh_bandai_namco").rglob("*.bvh*")),
        "cmu": sorted((data / "human_cmu_asfamc").rglob("*.amc*")),
    }
    rows = []
    for group, files in sources.items():
        files = files[: args.limit] if args.limit else files
        t0 = time.perf_counter()
        frames = 0
        for f in files:
            for r in retarget_file(f):
                rows.append({"group": group, "clip": r.name, "seconds": r.seconds, **r.quality.as_dict()})
                frames += r.motion.num_frames
        dt = time.perf_counter() - t0
        print(f"{group}: {len(files)} clips, {frames} frames in {dt:.1f} s = {frames / max(dt, 1e-9):.0f} frames/s")
    keys = [
        "swing_clearance_cm",
        "swing_clearance_p10_cm",
        "foot_skating_cm_s",
        "skating_paper_rule_cm_s",
        "penetration_cm",
        "floating_cm",
        "limit_violations",
        "ee_error_cm",
        "max_ee_error_cm",
    ]
    print(f"{'group':12s} {'clips':>5s} " + " ".join(f"{k:>24s}" for k in keys))
    from textop.data.corpus import MOVING_SHARE

    groups = {}
    for group in sources:
        groups[group] = [r for r in rows if r["group"] == group]
        groups[f"{group}-walk"] = [r for r in groups[group] if r["swing_share_pct"] >= MOVING_SHARE]
    for group, g in groups.items():
        if not g:
            continue
        med = [np.nanmedian([r[k] for r in g]) for k in keys]
        mx = [np.nanmax([r[k] for r in g]) for k in keys]
        print(
            f"{group:12s} {len(g):5d} " + " ".join(f"{m:11.3f} (max {x:7.2f})" for m, x in zip(med, mx, strict=False))
        )
    total_frames = sum(r["frames"] for r in rows)
    total_s = sum(r["seconds"] for r in rows)
    print(f"overall: {total_frames} frames, {total_frames / max(total_s, 1e-9):.0f} frames/s (per-clip timing)")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Data filtering as the paper does it (Appendix, shared preprocessing step 4).

(1) A privileged tracker (preset ``filter``: critic observations for the actor, no DR, relaxed
terminations without end-effector and pelvis height deviation) is trained on the unfiltered data
(``textop track train --preset filter``). (2) Its failure rate per motion — the fraction of episodes
started across the motion that fail under the relaxed terminations — decides: motions above 5 % are
dropped. (3) The rest are replayed whole with the standard terminations; any that fails is dropped.
"""

from __future__ import annotations

import csv
import json
import logging
import os
from pathlib import Path

import numpy as np

from textop.motion.motion import atomic_write
from textop.tracker.evaluate import OnnxPolicy, run_policy
from textop.tracker.motion_lib import read_motion_paths

log = logging.getLogger(__name__)


def episode_windows(name: str, motion, episode_s: float, stride_s: float):
    """Episodes of up to ``episode_s`` starting every ``stride_s`` along a motion (the training episodes)."""
    n, step = int(round(episode_s * motion.fps)), max(1, int(round(stride_s * motion.fps)))
    starts = range(0, max(1, motion.num_frames - int(motion.fps)), step)
    return [(f"{name}#{a}", motion.slice(a, min(a + n, motion.num_frames))) for a in starts]


def filter_motions(policy: str | os.PathLike, motions, out: str | os.PathLike, max_fail: float = 0.05,
                   episode_s: float = 10.0, stride_s: float = 2.0, seed: int = 0) -> dict:  # fmt: skip
    """Write ``kept.txt``, ``dropped.csv`` and ``filter_report.json`` under ``out``; return the report."""
    pol = OnnxPolicy(policy)
    items = read_motion_paths(motions)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # (2) failure rate under relaxed terminations over episodes spread along each motion
    episodes, owner = [], []
    for k, (name, m, _) in enumerate(items):
        w = episode_windows(name, m, episode_s, stride_s)
        episodes += w
        owner += [k] * len(w)
    log.info("filter: %d motions, %d relaxed episodes", len(items), len(episodes))
    res, _, _ = run_policy(pol, episodes, dr=False, seed=seed, pelvis_height=False, ee_height=False)
    owner = np.array(owner)
    fails = np.array([fell for _, _, _, fell in res], dtype=float)
    rate = np.array([fails[owner == k].mean() for k in range(len(items))])
    rows = []
    survivors = [k for k in range(len(items)) if rate[k] <= max_fail]
    for k in range(len(items)):
        if rate[k] > max_fail:
            rows.append((items[k][0], str(items[k][2]), f"relaxed failure rate {rate[k]:.3f} > {max_fail}"))
    # (3) standard terminations over the whole motion from its first frame
    kept = []
    if survivors:
        res, _, _ = run_policy(pol, [(items[k][0], items[k][1]) for k in survivors], dr=False, seed=seed)
        for k, (_, p, _, fell) in zip(survivors, res, strict=True):
            if fell:
                reason = f"failed with standard terminations at frame {len(p) - 1}"
                rows.append((items[k][0], str(items[k][2]), reason))
            else:
                kept.append(k)
    kept_text = "".join(f"{items[k][2]}\t{items[k][0]}\n" for k in kept)
    atomic_write(out / "kept.txt", lambda t: Path(t).write_text(kept_text))

    def write_csv(tmp):
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["motion", "file", "reason"])
            w.writerows(rows)

    atomic_write(out / "dropped.csv", write_csv)
    report = {
        "policy": str(policy), "max_fail": max_fail, "episode_s": episode_s, "stride_s": stride_s,
        "motions": len(items), "kept": len(kept), "dropped": len(rows),
        "failure_rate": {items[k][0]: float(rate[k]) for k in range(len(items))},
    }  # fmt: skip
    atomic_write(out / "filter_report.json", lambda t: Path(t).write_text(json.dumps(report, indent=1)))
    log.info("filter: kept %d / %d motions -> %s", len(kept), len(items), out)
    return report

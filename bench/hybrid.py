"""The hybrid controller on text scripts through the whole runtime (bundled generator, lock-step MuJoCo), per
locomotion prior, with optional pelvis kicks: falls, root path error, walked/reference distance per walking
command, wrist heights while waving. The figures of textop/assets/controllers/HYBRID_CARD.md come from here.

Run: .venv/bin/python bench/hybrid.py [--prior ppo fastsac] [--seeds 0-5] [--kick 0 0.5 1.0]
         [--script "stand:2, walk forward:4, turn left:3, wave right hand:4, walk forward:3, stand:2"]
         [--set arm_observation=reference ...]
A kick adds a horizontal pelvis velocity of that size (random direction) every 3 s of simulated time.
"""

from __future__ import annotations

import argparse
import logging
import tempfile
from pathlib import Path

import numpy as np

SCRIPT = "stand:2, walk forward:4, turn left:3, wave right hand:4, walk forward:3, stand:2"


def seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def run_once(script: str, seed: int, config, kick: float, folder: Path) -> dict:
    from textop.runtime.app import RunOptions, Session
    from textop.runtime.hybrid import HybridController
    from textop.runtime.replay import command_table

    session = Session(RunOptions(script=script, realtime=False, headless=True, seed=seed, controller="hybrid",
                                 record=str(folder)))  # fmt: skip
    session.controller = session.loop.controller = HybridController(config)
    rng = np.random.default_rng(1000 + seed)
    errors = []

    def hook(info):
        if session.robot.tripped is None:
            errors.append(float(np.linalg.norm(info["ref"].root_pos[0, :2] - info["state"].root_pos[:2])))
        if kick and info["tick"] and info["tick"] % 150 == 0:
            angle = rng.uniform(-np.pi, np.pi)
            with session.sim._lock:
                session.sim.data.qvel[:2] += kick * np.array([np.cos(angle), np.sin(angle)])

    session.loop.hooks.append(hook)
    summary = session.run()
    rows = command_table(folder)
    return {
        "fell_at": [round(t["time"], 1) for t in summary["safety_trips"] if t["reason"] == "fall"],
        "path_err": float(np.mean(errors)),
        "walk": [r["robot_travel_m"] / max(r["ref_travel_m"], 1e-6) for r in rows if "walk" in r["text"]],
        "wave": [(r["text"], r["robot_wrist_z"]) for r in rows if "wave" in r["text"]],
    }


def main() -> None:
    import dataclasses

    from textop.overrides import apply_overrides
    from textop.runtime.hybrid import HybridConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prior", nargs="+", default=["ppo", "fastsac"])
    ap.add_argument("--seeds", default="0-5")
    ap.add_argument("--kick", nargs="+", type=float, default=[0.0])
    ap.add_argument("--script", default=SCRIPT)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a HybridConfig field")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    print(f"script: {args.script}")
    for prior in args.prior:
        for kick in args.kick:
            cfg = apply_overrides(HybridConfig(prior=prior), args.set)
            cfg = HybridConfig.from_dict(dataclasses.asdict(cfg))  # validated
            falls, errs, walks = 0, [], []
            for seed in seeds(args.seeds):
                with tempfile.TemporaryDirectory() as tmp:
                    r = run_once(args.script, seed, cfg, kick, Path(tmp) / "run")
                falls += bool(r["fell_at"])
                errs.append(r["path_err"])
                walks += r["walk"]
                waves = "  ".join(f"{t}: L {z[0]:+.2f} R {z[1]:+.2f}" for t, z in r["wave"])
                walked = " ".join(f"{w:.2f}" for w in r["walk"])
                print(f"  {prior:8s} kick {kick:.1f}  seed {seed}: fell {r['fell_at'] or 'no'}  "
                      f"path {r['path_err']:.3f} m  walked {walked}  {waves}", flush=True)  # fmt: skip
            w = f"walked/ref min {min(walks):.2f}" if walks else ""
            print(f"{prior:8s} kick {kick:.1f} m/s: falls {falls}/{len(seeds(args.seeds))}, path error "
                  f"{min(errs):.3f}-{max(errs):.3f} m, {w}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()

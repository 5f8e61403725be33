"""The hybrid controller on text scripts through the whole runtime (bundled generator, lock-step MuJoCo), per
locomotion prior, with optional pelvis kicks: falls, root path error, walked/reference distance per walking
command, wrist heights while waving. The figures of textop/assets/controllers/HYBRID_CARD.md come from here.

Run: .venv/bin/python bench/hybrid.py [--prior ppo fastsac] [--seeds 0-5] [--kick 0 0.5 1.0]
         [--script "stand:2, walk forward:4, turn left:3, wave right hand:4, walk forward:3, stand:2"]
         [--set arm_observation=reference ...] [--model runs/x/model.pt] [--max-speed 0]
     .venv/bin/python bench/hybrid.py --speed-ceiling [--prior ppo fastsac]
     .venv/bin/python bench/hybrid.py --envelope [--prior ppo fastsac]
A kick adds a horizontal pelvis velocity of that size (random direction) every 3 s of simulated time.
--speed-ceiling: how fast the hybrid walks behind straight references of 0.6 / 0.9 / 1.2 m/s (the TrackingEnv,
DR off) with the prior's forward command capped at 1 (its training range), 1.5 and 2.
--envelope: the speed it keeps up with by direction (forward, backward, left, right, diagonals) behind straight
references at the envelope the runtime paces the reference to (textop.runtime.loco.ENVELOPE) and 1.25x it.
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


def run_once(script: str, seed: int, config, kick: float, folder: Path, model: str | None = None,
             max_speed: float | None = None) -> dict:  # fmt: skip
    from textop.runtime.app import RunOptions, Session
    from textop.runtime.hybrid import HybridController
    from textop.runtime.replay import command_table

    # The session builds its hybrid with the same prior, so its speed cap is the one `textop run` would use.
    session = Session(RunOptions(script=script, realtime=False, headless=True, seed=seed, controller="hybrid",
                                 loco_prior=config.prior, record=str(folder), model=model,
                                 max_speed=max_speed))  # fmt: skip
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


def speed_ceiling(prior: str, speeds=(0.6, 0.9, 1.2), caps=(1.0, 1.5, 2.0), seconds: float = 12.0) -> None:
    from textop.motion import Motion
    from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT
    from textop.runtime.hybrid import HybridConfig
    from textop.tracker.env import TrackingEnv
    from textop.tracker.evaluate import eval_env_config
    from textop.tracker.motion_lib import MotionLibrary
    from textop.tracker.residual import HybridBase

    n = int(seconds * 50)
    t = np.arange(n) / 50.0

    def straight(v):  # 1 s of standing, then v m/s along +x
        x = np.where(t < 1.0, 0.0, v * (t - 1.0))
        return Motion(fps=50.0, root_pos=np.stack([x, 0 * t, np.full(n, DEFAULT_ROOT_HEIGHT)], -1),
                      root_quat=np.tile([1.0, 0, 0, 0], (n, 1)), dof_pos=np.tile(DEFAULT_DOF_POS, (n, 1)))  # fmt: skip

    lib = MotionLibrary([(f"{v:g} m/s", straight(v)) for v in speeds])
    k = len(speeds)
    for cap in caps:
        env = TrackingEnv(eval_env_config(None, k, False, seconds + 1.0), lib, seed=0)
        env.auto_reset = False
        env.reset(np.arange(k), clip=np.arange(k), frame=np.zeros(k, dtype=np.int64))
        base = HybridBase(k, HybridConfig(prior=prior))
        base.high = base.high.copy()
        base.high[0] = cap
        base.reset(env, np.arange(k))
        fell = np.zeros(k, dtype=bool)
        start = n // 2  # measured over the second half, after the start-up
        for step in range(n - 2):
            _, _, done, extras = env.step_targets(base.targets(env))
            fell |= done.numpy() & ~extras["time_outs"].numpy()
            if step == start:
                x0 = env.sim.qpos[:, 0].copy()
        speed = (env.sim.qpos[:, 0] - x0) / ((n - 2 - start) / 50.0)
        env.close()
        rows = zip(speeds, speed, fell, strict=True)
        cells = "  ".join(f"ref {v:.1f} -> {s:.2f} m/s{' (fell)' if f else ''}" for v, s, f in rows)
        print(f"{prior:8s} command cap {cap:.1f}: {cells}", flush=True)


def envelope(prior: str, seconds: float = 12.0) -> None:
    """Robot speed behind straight references along each direction at the envelope's limit and 25 % above it."""
    from textop.motion import Motion
    from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT
    from textop.runtime.hybrid import HybridConfig
    from textop.runtime.loco import ENVELOPE
    from textop.tracker.env import TrackingEnv
    from textop.tracker.evaluate import eval_env_config
    from textop.tracker.motion_lib import MotionLibrary
    from textop.tracker.residual import HybridBase

    n = int(seconds * 50)
    t = np.arange(n) / 50.0
    env_limit = ENVELOPE[prior]
    cases = [(f * env_limit.limit(a), a) for f in (1.0, 1.25) for a in np.radians([0, 180, 90, -90, 45, 135])]

    def straight(v, a):  # 1 s of standing, then v m/s along direction a (the heading stays +x)
        s = np.where(t < 1.0, 0.0, v * (t - 1.0))
        return Motion(fps=50.0, root_pos=np.stack([s * np.cos(a), s * np.sin(a), np.full(n, DEFAULT_ROOT_HEIGHT)], -1),
                      root_quat=np.tile([1.0, 0, 0, 0], (n, 1)), dof_pos=np.tile(DEFAULT_DOF_POS, (n, 1)))  # fmt: skip

    k = len(cases)
    env = TrackingEnv(eval_env_config(None, k, False, seconds + 1.0),
                      MotionLibrary([(f"{v:.2f}@{a:.2f}", straight(v, a)) for v, a in cases]), seed=0)  # fmt: skip
    env.auto_reset = False
    env.reset(np.arange(k), clip=np.arange(k), frame=np.zeros(k, dtype=np.int64))
    base = HybridBase(k, HybridConfig(prior=prior))
    base.reset(env, np.arange(k))
    fell, start = np.zeros(k, dtype=bool), n // 2  # measured over the second half, after the start-up
    for step in range(n - 2):
        _, _, done, extras = env.step_targets(base.targets(env))
        fell |= done.numpy() & ~extras["time_outs"].numpy()
        if step == start:
            xy0 = env.sim.qpos[:, :2].copy()
    vel = (env.sim.qpos[:, :2] - xy0) / ((n - 2 - start) / 50.0)
    env.close()
    print(f"{prior}: envelope {env_limit}")
    for (v, a), d, f in zip(cases, vel, fell, strict=True):
        print(f"  reference {v:.2f} m/s at {np.degrees(a):+4.0f} deg -> robot {np.hypot(*d):.2f} m/s at "
              f"{np.degrees(np.arctan2(d[1], d[0])):+4.0f} deg{' (fell)' if f else ''}")  # fmt: skip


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
    ap.add_argument("--model", default=None, help="generator model.pt (default: the bundled one)")
    ap.add_argument("--max-speed", type=float, default=None,
                    help="the runtime's reference speed cap, m/s (default: the prior's top speed, as `textop run`; "
                         "0: off)")  # fmt: skip
    ap.add_argument("--speed-ceiling", action="store_true", help="walking speed behind fast straight references")
    ap.add_argument("--envelope", action="store_true", help="walking speed by direction at the paced envelope")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    if args.speed_ceiling or args.envelope:
        for prior in args.prior:
            (envelope if args.envelope else speed_ceiling)(prior)
        return
    print(f"script: {args.script}")
    for prior in args.prior:
        for kick in args.kick:
            cfg = apply_overrides(HybridConfig(prior=prior), args.set)
            cfg = HybridConfig.from_dict(dataclasses.asdict(cfg))  # validated
            falls, errs, walks = 0, [], []
            for seed in seeds(args.seeds):
                with tempfile.TemporaryDirectory() as tmp:
                    r = run_once(args.script, seed, cfg, kick, Path(tmp) / "run", args.model, args.max_speed)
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

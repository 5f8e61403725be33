"""Push recovery of a runtime controller: one horizontal push of the pelvis while it follows a script (lock-step
MuJoCo, bundled generator), in evenly spaced directions around the robot's heading; per push the planar distance
from the robot's pelvis to its reference 1 s after the push and at the end, and falls. A controller that reads its
drift (a fine-tuned wbt export's anchor input, the hybrid's position correction) comes back; one that does not
stays where the push left it.

Run: .venv/bin/python bench/push.py [--controller wbt] [--policy FILE.onnx] [--speed 0.4] [--directions 4]
     [--script "stand:8"] [--at 2] [--seeds 0]
"""

from __future__ import annotations

import argparse

import numpy as np


def push_once(controller: str, policy: str | None, script: str, seed: int, speed: float, angle: float,
              at_s: float) -> dict:  # fmt: skip
    from textop.geometry import quat_yaw
    from textop.runtime.app import RunOptions, Session

    session = Session(RunOptions(script=script, realtime=False, headless=True, seed=seed, controller=controller,
                                 policy=policy))  # fmt: skip
    push_tick, after_tick = round(at_s * 50), round((at_s + 1.0) * 50)
    seen = {}

    def hook(info):
        state = info["state"]
        distance = float(np.linalg.norm(info["ref"].root_pos[0, :2] - state.root_pos[:2]))
        if info["tick"] == push_tick:
            heading = float(quat_yaw(state.base_quat[None])[0]) + angle
            with session.sim._lock:
                session.sim.data.qvel[:2] += speed * np.array([np.cos(heading), np.sin(heading)])
        if info["tick"] == after_tick:
            seen["after_1s"] = distance
        if session.robot.tripped is None:
            seen["end"] = distance

    session.loop.hooks.append(hook)
    summary = session.run()
    falls = [round(t["time"], 1) for t in summary["safety_trips"] if t["reason"] == "fall"]
    return {"after_1s": seen.get("after_1s", float("nan")), "end": seen.get("end", float("nan")), "falls": falls}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--controller", default="auto", help="the runtime's --controller (default: auto)")
    ap.add_argument("--policy", default=None, help="a controller file (as textop run --policy)")
    ap.add_argument("--script", default="stand:8", help="what the robot is told (textop run --script)")
    ap.add_argument("--speed", type=float, default=0.4, help="the push: m/s added to the pelvis")
    ap.add_argument("--at", type=float, default=2.0, help="seconds into the script")
    ap.add_argument("--directions", type=int, default=4, help="pushes evenly spaced around the heading, from ahead")
    ap.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per direction")
    args = ap.parse_args()
    if args.directions < 1 or args.seeds < 1:
        ap.error("--directions and --seeds must be at least 1")
    print(f"{args.controller}{' ' + args.policy if args.policy else ''}: {args.script!r}, {args.speed} m/s push at "
          f"{args.at} s; distance to the reference 1 s after it and at the end (m)")  # fmt: skip
    rows = []
    for k in range(args.directions):
        angle = 2 * np.pi * k / args.directions
        for seed in range(args.seeds):
            r = push_once(args.controller, args.policy, args.script, seed, args.speed, angle, args.at)
            rows.append(r)
            print(f"  push {np.degrees(angle):5.0f} deg  seed {seed}: after 1 s {r['after_1s']:.3f}  end "
                  f"{r['end']:.3f}  fell {r['falls'] or 'no'}")  # fmt: skip
    end = np.array([r["end"] for r in rows])
    print(f"falls {sum(bool(r['falls']) for r in rows)}/{len(rows)}, distance at the end median {np.median(end):.3f} "
          f"max {end.max():.3f} m")  # fmt: skip


if __name__ == "__main__":
    main()

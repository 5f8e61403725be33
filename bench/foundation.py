"""Foundation figures: import speed, FK speed (MuJoCo numpy vs torch), feature codec, render speed.

Run: .venv/bin/python bench/foundation.py [--data ../shared/data] [--no-render]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import torch  # noqa: E402


def timed(fn, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    from textop.geometry import quat_normalize
    from textop.motion.features import features_to_motion, motion_to_features
    from textop.motion.io import import_motions
    from textop.robot import TorchFK, fk_mujoco, joint_limits

    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "shared" / "data"))
    ap.add_argument("--no-render", action="store_true")
    args = ap.parse_args()
    rows = []

    lafan = Path(args.data) / "g1_lafan1_unitree"
    if lafan.is_dir():
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            report = import_motions([lafan], tmp, progress=False)
            dt = time.perf_counter() - t0
        rows.append(("import LAFAN1-G1 (16 csv.gz, 30->50 Hz + contacts)", f"{report.frames / dt:,.0f} frames/s",
                     f"{report.frames} frames in {dt:.1f} s"))  # fmt: skip
    else:
        rows.append(("import", "skipped", f"no data at {lafan}"))

    n = 20000
    rng = np.random.default_rng(0)
    lim = joint_limits()
    rp, rq = rng.normal(size=(n, 3)), quat_normalize(rng.normal(size=(n, 4)))
    q = rng.uniform(lim[:, 0], lim[:, 1], (n, 29))
    dt, _ = timed(lambda: fk_mujoco(rp, rq, q))
    rows.append(("FK MuJoCo (numpy, mj_kinematics per frame)", f"{n / dt:,.0f} frames/s", f"{n} frames"))
    for threads in (1, 2):
        torch.set_num_threads(threads)
        for dtype in (torch.float32, torch.float64):
            fk = TorchFK(dtype=dtype)
            args_t = [torch.tensor(a, dtype=dtype) for a in (rp, rq, q)]
            with torch.no_grad():
                dt, _ = timed(lambda fk=fk, a=args_t: fk(*a))
            rows.append(
                (
                    f"FK torch {str(dtype)[6:]} ({threads} thread)",
                    f"{n / dt:,.0f} frames/s",
                    "batched, no grad",
                )
            )
    fk = TorchFK()
    a = [torch.tensor(x, dtype=torch.float32) for x in (rp, rq, q)]
    a[2].requires_grad_(True)

    def fwd_bwd():
        pos, _ = fk(*a)
        pos.square().sum().backward()

    dt, _ = timed(fwd_bwd)
    rows.append(("FK torch float32 forward+backward", f"{n / dt:,.0f} frames/s", "2 threads"))

    from textop.motion import Motion

    m = Motion(fps=50, root_pos=rp * 0 + [0, 0, 0.76], root_quat=rq, dof_pos=q, contacts=np.zeros((n, 2)))
    dt, (feats, init) = timed(lambda: motion_to_features(m))
    rows.append(("features encode (numpy)", f"{n / dt:,.0f} frames/s", ""))
    dt, _ = timed(lambda: features_to_motion(feats, init))
    rows.append(("features decode -> Motion (numpy, incl. validation)", f"{n / dt:,.0f} frames/s", ""))

    if not args.no_render:
        from textop.motion.render import MotionRenderer

        r = MotionRenderer(640, 480)
        qpos = np.concatenate([[0, 0, 0.76, 1, 0, 0, 0], np.zeros(29)])
        r.frame(qpos)
        k = 40
        t0 = time.perf_counter()
        for _ in range(k):
            r.frame(qpos)
        dt = time.perf_counter() - t0
        r.close()
        rows.append(("render 640x480 offscreen (" + os.environ.get("MUJOCO_GL", "?") + ")", f"{k / dt:.1f} frames/s",
                     "without video encoding"))  # fmt: skip

    width = max(len(r[0]) for r in rows)
    for name, fig, extra in rows:
        print(f"{name:<{width}}  {fig:>18}  {extra}")


if __name__ == "__main__":
    main()

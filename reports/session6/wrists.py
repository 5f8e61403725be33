"""Wrist heights above the pelvis for a text schedule over seeds: python wrists.py MODEL SPEC [SEEDS]."""
import sys

import numpy as np
import torch

from textop.generator.model import MotionGenerator
from textop.generator.stream import StreamingGenerator, generate_schedule, parse_schedule
from textop.robot import body_index, fk_mujoco

torch.set_num_threads(1)
model = MotionGenerator.load(sys.argv[1])
spec, seeds = sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 10
wr = body_index(["left_wrist_yaw_link", "right_wrist_yaw_link"])
seed0 = int(__import__("os").environ.get("SEED0", "0"))
for s in range(seed0, seed0 + seeds):
    import os
    sg = StreamingGenerator(model, seed=s, cfg_scale=float(os.environ["CFG"]) if "CFG" in os.environ else None,
                            start=os.environ.get("START", "default"))
    m = generate_schedule(sg, parse_schedule(spec))[0]
    pos, _ = fk_mujoco(m.root_pos, m.root_quat, m.dof_pos)
    z = pos[:, wr, 2] - m.root_pos[:, 2:3]
    marks = " ".join(f"{f}:{z[f,0]:+.2f}/{z[f,1]:+.2f}" for f in range(0, len(z), 25))
    tail = z[50:].mean(0)
    travel = np.linalg.norm(m.root_pos[-1, :2] - m.root_pos[0, :2])
    print(f"seed {s}: mean50+ L {tail[0]:.2f} R {tail[1]:.2f} L-R {tail[0]-tail[1]:+.2f} travel {travel:.2f} | {marks}")

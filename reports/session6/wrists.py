"""Wrist heights above the pelvis for a text schedule over seeds, every 25 frames and the mean from frame 50:
python wrists.py MODEL SPEC [SEEDS=10]; env SEED0 (first seed), CFG (guidance scale), START (default|rest)."""
import os
import sys

import numpy as np
import torch

from textop.generator.model import MotionGenerator
from textop.generator.stream import StreamingGenerator, generate_schedule, parse_schedule
from textop.robot import wrist_heights

torch.set_num_threads(1)
model = MotionGenerator.load(sys.argv[1])
spec, seeds = sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 10
seed0 = int(os.environ.get("SEED0", "0"))
cfg = float(os.environ["CFG"]) if "CFG" in os.environ else None
for s in range(seed0, seed0 + seeds):
    sg = StreamingGenerator(model, seed=s, cfg_scale=cfg, start=os.environ.get("START", "default"))
    m = generate_schedule(sg, parse_schedule(spec))[0]
    z = wrist_heights(m.root_pos, m.root_quat, m.dof_pos)
    marks = " ".join(f"{f}:{z[f, 0]:+.2f}/{z[f, 1]:+.2f}" for f in range(0, len(z), 25))
    tail = z[50:].mean(0)
    travel = np.linalg.norm(m.root_pos[-1, :2] - m.root_pos[0, :2])
    print(f"seed {s}: mean50+ L {tail[0]:.2f} R {tail[1]:.2f} L-R {tail[0] - tail[1]:+.2f} travel {travel:.2f} | {marks}")

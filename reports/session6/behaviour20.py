"""Pass counts of the issue's behaviour checks over many seeds (the tests use seeds 0-2):
python behaviour20.py MODEL [SEEDS=20]. Same measures as tests/generator/test_bundled.py."""
import sys

import numpy as np
import torch

from textop.generator.model import MotionGenerator
from textop.generator.stream import StreamingGenerator, generate_schedule, parse_schedule
from textop.robot import wrist_heights

torch.set_num_threads(1)
model = MotionGenerator.load(sys.argv[1])
n = int(sys.argv[2]) if len(sys.argv) > 2 else 20


def run(spec, seed):
    return generate_schedule(StreamingGenerator(model, seed=seed), parse_schedule(spec))[0]


def travel(m):
    return float(np.linalg.norm(m.root_pos[-1, :2] - m.root_pos[0, :2]))


def wrists(m):
    return wrist_heights(m.root_pos, m.root_quat, m.dof_pos)


walk = np.array([travel(run("walk:3", s)) for s in range(n)])
stand = [run("stand:3", s) for s in range(n)]
stand_travel = np.array([travel(m) for m in stand])
stand_hand = np.array([wrists(m).max() for m in stand])
lr = np.array([np.subtract(*wrists(run("stand:1, wave left hand:3", s))[50:].mean(0)) for s in range(n)])
rl = np.array([np.subtract(*wrists(run("stand:1, wave right hand:3", s))[50:].mean(0)) for s in range(n)])
print(f"{sys.argv[1]}: {n} seeds")
print(f"walk 3 s >= 1 m: {np.sum(walk >= 1)}/{n} (min {walk.min():.2f}, median {np.median(walk):.2f} m)")
print(f"stand 3 s < 0.3 m: {np.sum(stand_travel < 0.3)}/{n} (max {stand_travel.max():.2f} m); "
      f"highest wrist above pelvis: median {np.median(stand_hand):.2f}, max {stand_hand.max():.2f} m")
print(f"wave left L > R + 0.05: {np.sum(lr > 0.05)}/{n} (L - R min {lr.min():+.2f}, median {np.median(lr):+.2f} m)")
print(f"wave right R > L + 0.05: {np.sum(rl < -0.05)}/{n} (R - L min {-rl.max():+.2f}, median {-np.median(rl):+.2f} m)")

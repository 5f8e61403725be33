"""Synthetic 'stand' clips that start in the G1 default pose (where the runtime starts the robot and the
generator's stream) and settle within 1 s into a real still standing moment of the corpus, which then
continues for 1.5 s. The corpus has no one standing in the robot's default pose, so without these the
model's 'stand' from there is arbitrary (session 5: it raised the right hand).
usage: python make_settle_clips.py CORPUS_CLIPS OUT_DIR [N=30]"""
import sys
from pathlib import Path

import numpy as np

from textop.data.primitives import load_motion_folder
from textop.geometry import quat_from_euler, quat_to_euler
from textop.motion.contacts import compute_contacts
from textop.motion.features import motion_to_features
from textop.motion.motion import Motion, save_motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT

src, out = Path(sys.argv[1]), Path(sys.argv[2])
n = int(sys.argv[3]) if len(sys.argv) > 3 else 30
hold, blend, after = 25, 50, 75
clips = load_motion_folder(src)
feats = [motion_to_features(m)[0] for m in clips]
scale = np.concatenate(feats).std(0) + 1e-6
cands = []
for ci, (m, f) in enumerate(zip(clips, feats)):
    for s, e, t in m.labels:
        if t != "stand" or s == 0 or e - s < after + 2:
            continue
        change = np.abs(np.diff(f[s:e], axis=0) / scale).mean(1)
        energy = np.convolve(change, np.ones(25) / 25, mode="valid")[: e - s - after]
        if len(energy):
            i = int(np.argmin(energy))
            cands.append((float(energy[i]), ci, s + i))
cands.sort()
used, made = set(), 0
out.mkdir(parents=True, exist_ok=True)
for energy, ci, f0 in cands:
    if ci in used:
        continue  # one moment per clip, for variety
    used.add(ci)
    m = clips[ci]
    tail = m.slice(f0, f0 + after)
    roll, pitch, yaw = quat_to_euler(tail.root_quat[0])
    w = np.r_[np.zeros(hold), 0.5 - 0.5 * np.cos(np.pi * np.arange(1, blend + 1) / blend)]  # smooth 0 -> 1
    k = len(w)
    dof = DEFAULT_DOF_POS + w[:, None] * (tail.dof_pos[0] - DEFAULT_DOF_POS)
    pos = np.tile(tail.root_pos[0], (k, 1))
    pos[:, 2] = DEFAULT_ROOT_HEIGHT + w * (tail.root_pos[0, 2] - DEFAULT_ROOT_HEIGHT)
    quat = quat_from_euler(w * roll, w * pitch, np.full(k, yaw))
    root_pos, root_quat = np.r_[pos, tail.root_pos], np.r_[quat, tail.root_quat]
    dof_pos = np.r_[dof, tail.dof_pos]
    clip = Motion(50.0, root_pos, root_quat, dof_pos, compute_contacts(root_pos, root_quat, dof_pos),
                  labels=[(0, len(root_pos), "stand")], source=f"settle:{m.source}")  # fmt: skip
    save_motion(clip, out / f"settle_{made:02d}.npz")
    made += 1
    if made >= n:
        break
print(f"wrote {made} settle clips to {out} (from {len(cands)} still stand moments)")

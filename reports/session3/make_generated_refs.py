"""Generated standing/gesture text streams (the paper's augmentation idea) as tracker training clips."""
import numpy as np, torch
from textop.generator.model import MotionGenerator, bundled_model_path
from textop.generator.stream import StreamingGenerator, generate_schedule
from textop.motion.motion import save_motion
torch.set_num_threads(2)
TEXTS = ["stand", "wave right hand", "wave left hand", "wave both hands", "bow", "raise up left hand",
         "raise up right hand", "beckon someone over", "wave goodbye", "guide the way", "stand"]
model = MotionGenerator.load(bundled_model_path())
rng = np.random.default_rng(0)
kept = 0
for i in range(60):
    sched = [(str(rng.choice(TEXTS)), float(rng.uniform(2.0, 5.0))) for _ in range(5)]
    g = StreamingGenerator(model, seed=i)
    m, _ = generate_schedule(g, sched)
    travel = np.linalg.norm(m.root_pos[:, :2] - m.root_pos[0, :2], axis=1).max()
    if travel > 1.0 or m.root_pos[:, 2].min() < 0.6:
        continue
    save_motion(m, f"data/tracker_gen/gen_{i:03d}.npz"); kept += 1
print("kept", kept)

"""Generated text streams from the bundled generator (the paper's augmentation idea) as tracker clips:
standing gestures, as in session 3, plus slow walks and turns, the runtime's own motion distribution."""
import sys
import numpy as np, torch
from textop.generator.model import MotionGenerator, bundled_model_path
from textop.generator.stream import StreamingGenerator, generate_schedule
from textop.motion.motion import save_motion
torch.set_num_threads(1)
GESTURES = ["stand", "wave right hand", "wave left hand", "wave both hands", "bow", "raise up left hand",
            "raise up right hand", "beckon someone over", "wave goodbye", "guide the way", "stand"]
MOVES = ["walk", "walk forward", "turn left", "turn right", "walk backward"]
out, n = sys.argv[1], int(sys.argv[2])
rng_seed, seed_base = (int(sys.argv[3]), int(sys.argv[4])) if len(sys.argv) > 4 else (4, 1000)  # session 5: 5 2000
model = MotionGenerator.load(__import__("os").environ.get("MODEL") or bundled_model_path())  # MODEL=path: another generator
rng = np.random.default_rng(rng_seed)
kept = 0
for i in range(n):
    texts = GESTURES + MOVES if i % 2 else GESTURES
    sched = [(str(rng.choice(texts)), float(rng.uniform(2.0, 5.0))) for _ in range(5)]
    m, _ = generate_schedule(StreamingGenerator(model, seed=seed_base + i), sched)
    if m.root_pos[:, 2].min() < 0.6:
        continue
    save_motion(m, f"{out}/gen_{i:03d}.npz"); kept += 1
print("kept", kept, "of", n)

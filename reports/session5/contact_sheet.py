"""Contact sheet of an mp4 (no ffmpeg here): N frames evenly spaced, tiled, each stamped with its time.
usage: python contact_sheet.py VIDEO.mp4 OUT.png [N=12] [COLS=4]"""
import sys

import imageio.v3 as iio
import numpy as np
from PIL import Image, ImageDraw

video, out = sys.argv[1], sys.argv[2]
n, cols = (int(sys.argv[3]) if len(sys.argv) > 3 else 12), (int(sys.argv[4]) if len(sys.argv) > 4 else 4)
frames = iio.imread(video)
meta = iio.immeta(video)
fps = float(meta.get("fps", 25.0))
idx = np.linspace(0, len(frames) - 1, n).astype(int)
h, w = frames.shape[1:3]
rows = (n + cols - 1) // cols
sheet = Image.new("RGB", (cols * w, rows * h), "white")
for k, i in enumerate(idx):
    im = Image.fromarray(frames[i])
    ImageDraw.Draw(im).text((8, 8), f"t = {i / fps:.1f} s", fill=(255, 255, 0))
    sheet.paste(im, ((k % cols) * w, (k // cols) * h))
sheet.save(out)
print(f"{out}: {n} of {len(frames)} frames at {fps:g} fps")

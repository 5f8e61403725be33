"""A training checkpoint (runs/X/checkpoints/last.pt) as a loadable model file: python ckpt_to_model.py CKPT OUT."""
import sys

import torch

from textop.generator.config import GeneratorConfig
from textop.generator.model import MotionGenerator

ck = torch.load(sys.argv[1], map_location="cpu", weights_only=False)
model = MotionGenerator(GeneratorConfig.from_dict(ck["config"]))
model.load_state_dict(ck["model"])
model.save(sys.argv[2])
print(f"{sys.argv[2]}: stage {ck['stage']} step {ck['step']}")

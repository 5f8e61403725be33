"""The paper's "DART+Retarget" baseline: generate on the HUMAN skeleton, then retarget to the G1.

The generator is ours (same VAE + latent diffusion, configs and training loop) trained on the Bandai
human feature (``textop.baselines.human_features``, representation ``human_bandai``) from the corpus's
Bandai BVH clips and labels (``textop.baselines.human_data``); the G1 FK losses are off for it (human skeleton).
``DartRetargetGenerator`` has ``StreamingGenerator``'s interface (``reset(initial, seed)``,
``step(text) -> Primitive``), so the evaluation protocols score its retargeted G1 motion exactly like
the other rows.

Streaming retargeting: the corpus's mink IK (``textop.retarget.ik``) runs frame by frame and keeps its
configuration between steps. Its targets (``build_targets``) are computed on a window of human frames:
an anchor of ``ANCHOR_FRAMES`` standing frames, always first, then the last ``HUMAN_WINDOW`` frames.
``build_targets`` aligns a clip by its first 0.5 s, so the fixed anchor keeps one frame of reference
for the whole stream (the IK state stays valid); scale, ground height and contacts are re-estimated on
each window. The joint smoothing and the height correction (feet on the ground while in contact) of the
offline retargeter run on the last ``G1_TAIL`` frames plus the new ones.

Start: a human generator's history cannot be made from a G1 pose (no inverse retargeting), so every
reset starts the human from the model's rest pose (a real standing moment of its training data, saved
by training as ``rest_history``) and only the G1's placement follows ``initial``: the retargeted stand
is moved and turned so that its last frame sits at ``initial``'s second-to-last frame (the history's last
frame; the first generated frame takes ``initial``'s last frame's slot), as ``StreamingGenerator`` does.

Training: ``python -m textop.baselines.dart_retarget train --corpus data/corpus --out runs/NAME``.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
import torch

from textop.baselines.human_features import BANDAI_JOINTS, BANDAI_PARENTS, HumanBandai
from textop.generator.model import MotionGenerator
from textop.generator.sampler import Primitive, PrimitiveSampler
from textop.geometry import quat_continuous, quat_mul, quat_to_euler, rotate_z, yaw_quat
from textop.motion.motion import Motion, MotionError
from textop.retarget.ik import IKConfig, Retargeter
from textop.retarget.skeleton import HumanMotion
from textop.retarget.targets import TargetConfig, Targets, build_targets

log = logging.getLogger(__name__)

REPRESENTATION = HumanBandai.name
ANCHOR_FRAMES = 25  # build_targets takes the heading from a window's first 0.5 s
HUMAN_WINDOW = 100  # recent human frames per retargeting window (contacts, smoothing, scale)
G1_TAIL = 32  # previous G1 frames for smoothing and height correction of a new primitive
DEFAULT_CACHE = Path("data") / "human_bandai"  # resampled BVH arrays (licensed data: ignored by git)


def is_human_model(model: MotionGenerator) -> bool:
    """True for a generator trained on a human skeleton (its saved config names the representation)."""
    return model.representation.skeleton != "g1"


class StreamingRetargeter(Retargeter):
    """The offline retargeter's per-frame IK, continued across calls (its configuration is the state)."""

    def begin(self, targets: Targets) -> np.ndarray:
        """Solve every frame of ``targets`` from the standing pose; returns raw qpos (T, nq)."""
        q = self._standing_q()
        q[:2] = targets.points["pelvis"][0, :2]
        self.configuration.update(q)
        return self.solve_frames(targets, 0, fresh=True)


class DartRetargetGenerator(PrimitiveSampler):
    """Human-skeleton generator + streaming retargeting behind ``StreamingGenerator``'s interface.

    Every ``reset`` starts the HUMAN from the model's rest pose (a real standing moment of the training
    data), whatever ``initial`` is: a G1 pose cannot seed a human history. ``initial`` only places and
    turns the retargeted G1 motion (see the module doc)."""

    def __init__(self, model: MotionGenerator, seed: int = 0, cfg_scale: float | None = None, text_encoder=None,
                 ik: IKConfig | None = None, targets: TargetConfig | None = None):  # fmt: skip
        if not is_human_model(model):
            raise ValueError(f"{model.representation.name} is a G1 representation: use StreamingGenerator")
        rest = model.meta.get("rest_history")
        if rest is None:
            raise ValueError("the human model has no rest_history (a standing pose of its training data) to start "
                             "from; its training data had no 'stand' label")  # fmt: skip
        super().__init__(model, seed, cfg_scale, text_encoder)
        self._rest = np.asarray(rest, dtype=np.float64)[-self.history_len :]
        self.retargeter = StreamingRetargeter(ik)
        self.target_cfg = targets or TargetConfig()
        self.reset()

    # ---------------------------------------------------------------- state
    def reset(self, initial: Motion | None = None, seed: int | None = None) -> None:
        """Human at the rest pose; the retargeted stand placed at ``initial``'s second-to-last frame
        (>= history + 1 frames, 50 Hz), or at the origin facing +x without one."""
        h = self.history_len
        if initial is not None:
            if initial.num_frames < h + 1:
                raise MotionError(f"initial motion needs >= {h + 1} frames, got {initial.num_frames}")
            if abs(initial.fps - 50.0) > 1e-6:
                raise MotionError(f"initial motion must be 50 Hz, got {initial.fps}")
        self.frame = 0
        self.gen = torch.Generator().manual_seed(self.seed if seed is None else seed)
        d = self.rep.decode_arrays(self._rest, np.zeros(3), 0.0)
        self.history = self._rest.astype(np.float32)
        self.next_pos, self.next_yaw = self.rep.next_pose(self._rest, d, 0.0)
        self._anchor = (np.repeat(d.body_pos[:1], ANCHOR_FRAMES, 0), np.repeat(d.orientations[:1], ANCHOR_FRAMES, 0))
        self._recent = (d.body_pos, d.orientations)
        targets = self._targets()
        raw = self.retargeter.begin(targets)
        self._raw_tail, self._contact_tail = raw[-G1_TAIL:], targets.contacts[-G1_TAIL:]
        pos, quat, _, _ = self.retargeter.postprocess(self._raw_tail, self._contact_tail)
        yaw_c = float(quat_to_euler(quat[-1])[2])
        if initial is None:
            goal_pos, goal_yaw = np.zeros(3), 0.0
        else:
            goal_pos, goal_yaw = initial.root_pos[-2], float(quat_to_euler(initial.root_quat[-2])[2])
        self._place_yaw = goal_yaw - yaw_c
        shift = goal_pos - rotate_z(np.asarray(self._place_yaw), pos[-1])
        self._place_shift = np.array([shift[0], shift[1], 0.0])
        self._last_quat = quat_mul(yaw_quat(np.asarray(self._place_yaw)), quat[-1])

    def _targets(self) -> Targets:
        pos = np.concatenate([self._anchor[0], self._recent[0]])
        quat = np.concatenate([self._anchor[1], self._recent[1]])
        human = HumanMotion(fps=50.0, joint_names=list(BANDAI_JOINTS), parents=list(BANDAI_PARENTS), positions=pos,
                            orientations=quat, skeleton="bandai", source="human generator")  # fmt: skip
        return build_targets(human, "bandai", self.target_cfg)

    # ---------------------------------------------------------------- sampling
    def step(self, text: str) -> Primitive:
        """Next 8 human frames for ``text``, retargeted; ``features`` are the human features."""
        t0 = time.perf_counter()
        emb = np.asarray(self.text_encoder.encode([text])[0], dtype=np.float32)
        fut = self.sample_features(self.history, emb, self.noises()).astype(np.float64)
        d = self.rep.decode_arrays(fut, self.next_pos, self.next_yaw)
        self.next_pos, self.next_yaw = self.rep.next_pose(fut, d, self.next_yaw)
        self.history = fut[-self.history_len :].astype(np.float32)
        self._recent = tuple(np.concatenate([a, b])[-HUMAN_WINDOW:] for a, b in
                             zip(self._recent, (d.body_pos, d.orientations), strict=True))  # fmt: skip
        targets = self._targets()
        n = len(fut)
        raw = np.concatenate([self._raw_tail, self.retargeter.solve_frames(targets, targets.num_frames - n)])
        contacts = np.concatenate([self._contact_tail, targets.contacts[-n:]])
        self._raw_tail, self._contact_tail = raw[-G1_TAIL:], contacts[-G1_TAIL:]
        pos, quat, dof = (x[-n:] for x in self.retargeter.postprocess(raw, contacts)[:3])
        yaw = np.asarray(self._place_yaw)
        pos = rotate_z(yaw, pos) + self._place_shift
        quat = quat_continuous(quat_mul(yaw_quat(yaw), quat))
        if float(np.dot(quat[0], self._last_quat)) < 0:
            quat = -quat
        self._last_quat = quat[-1]
        labels = [(0, n, text.strip())] if text.strip() else []
        motion = Motion(50.0, pos, quat, dof, labels=labels, source="textop.dart_retarget")
        self.frame += n
        return Primitive(fut, motion, (time.perf_counter() - t0) * 1e3)


# ----------------------------------------------------------------------------------------------- training
def train_human(corpus, out, preset: str = "cpu", overrides=(), threads: int | None = 1, resume: bool = False,
                stop_after: int | None = None, cache=DEFAULT_CACHE, progress: bool = True):  # fmt: skip
    """Train the generator on the corpus's Bandai human clips (``textop.baselines.human_data``), validation split as
    the G1 corpus's; the data settings go in as overrides, so ``resume`` checks they did not change."""
    from textop.baselines.human_data import g1_validation_sources, load_bandai_clips, matching_val_fraction
    from textop.generator.config import get_preset
    from textop.generator.train import train
    from textop.overrides import apply_overrides

    clips = load_bandai_clips(corpus, cache)
    f = matching_val_fraction(clips, g1_validation_sources(corpus))
    sets = [f"data.representation={REPRESENTATION!r}", "data.mirror=False", f"data.val_fraction={f!r}", *overrides]
    cfg = apply_overrides(get_preset(preset), sets)
    log.info("%d human clips, validation fraction %.4f (the G1 corpus's validation sources)", len(clips), f)
    return train(cfg, None, out, resume=resume, threads=threads, stop_after=stop_after, progress=progress,
                 motions=clips, overrides=sets if resume else ())  # fmt: skip


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m textop.baselines.dart_retarget",
                                description="DART+Retarget baseline: train the human-skeleton generator")  # fmt: skip
    sub = p.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("train", help="train on the corpus's Bandai BVH clips (needs ../shared/data)")
    tr.add_argument("--corpus", default="data/corpus", help="corpus folder of `textop data build`")
    tr.add_argument("--out", required=True, help="run folder, e.g. runs/abl_dart")
    tr.add_argument("--preset", default="cpu", choices=["cpu", "paper"])
    tr.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override (repeatable)")
    tr.add_argument("--threads", type=int, default=1)
    tr.add_argument("--steps", type=int, default=None, help="stop after this many steps (then --resume)")
    tr.add_argument("--resume", action="store_true")
    tr.add_argument("--cache", default=str(DEFAULT_CACHE), help="folder for the resampled BVH arrays")
    tr.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    from textop.generator.train import TrainError

    try:
        res = train_human(args.corpus, args.out, args.preset, args.set, args.threads, args.resume, args.steps,
                          args.cache, not args.no_progress)  # fmt: skip
    except (TrainError, MotionError, FileNotFoundError, ValueError) as e:
        log.error("%s", e)
        return 1
    log.info("stopped at stage %s step %d: %s", res.stage, res.step,
             {k: round(v, 5) for k, v in res.last_losses.items()})  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

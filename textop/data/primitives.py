"""Training samples of consecutive overlapping motion primitives (2 history + 8 future frames each).

A sample is a window of ``history + future * num_primitives`` feature frames (34 for the paper's
N_prim = 4) of the configured representation (``textop.motion.representations``; our 69-d feature by
default); primitive k covers window frames [8k, 8k + 10): history [8k, 8k + 2), future
[8k + 2, 8k + 10). Each primitive carries the text of the label covering most of its future
frames ('' where none: the null condition of classifier-free guidance).
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from textop.motion.features import FeatureStats
from textop.motion.io import files_below
from textop.motion.mirror import mirror_motion
from textop.motion.motion import Motion, MotionError, atomic_write, load_motion
from textop.motion.representations import get_representation

log = logging.getLogger(__name__)


@dataclass
class PrimitiveConfig:
    history: int = 2
    future: int = 8
    num_primitives: int = 4
    stride: int = 4  # feature frames between the starts of consecutive samples
    mirror: bool = True
    val_fraction: float = 0.1
    representation: str = "ours"  # per-frame feature: ours, beyondmimic, humanml3d, robotmdm
    # Learn left/right texts on one side only: the generator's training gives no loss to primitives whose
    # (kept) text names only the left side - their mirror copies, which name the right side, teach it - and
    # the sampler mirrors the history, the text and the output for such texts. MiniLM puts 'wave left hand'
    # and 'wave right hand' at cosine 0.96, too close for a small model; the robot's mirror symmetry makes
    # the two exact mirror images instead. The windows stay: dropping them (as first done) also dropped the
    # sideless primitives next to left-side ones, so 'stand' learnt the lead-in of right waves only.
    canonical_side: bool = False

    @property
    def window(self) -> int:
        return self.history + self.future * self.num_primitives


def load_motion_folder(folder) -> list[Motion]:
    """Every textop .npz below ``folder`` (sorted, linked subfolders too); unreadable files raise naming
    the file."""
    files = files_below(folder, ".npz")
    if not files:
        raise MotionError(f"no .npz motions found in {folder}")
    return [load_motion(f) for f in files]


def _source_key(motion: Motion) -> str:
    return motion.source or f"<unnamed:{id(motion)}>"


def split_by_source(motions: Sequence[Motion], val_fraction: float) -> tuple[list[Motion], list[Motion]]:
    """Deterministic split by source file: sources sorted by hash, the first ceil(f * n) go to val."""
    sources = sorted({_source_key(m) for m in motions}, key=lambda s: hashlib.sha1(s.encode()).hexdigest())
    n_val = int(np.ceil(val_fraction * len(sources))) if len(sources) > 1 and val_fraction > 0 else 0
    val_sources = set(sources[:n_val])
    train = [m for m in motions if _source_key(m) not in val_sources]
    val = [m for m in motions if _source_key(m) in val_sources]
    return train, val


def primitive_text(labels, start: int, end: int) -> str:
    """Text of the label covering most frames of [start, end); '' if none covers any."""
    best, best_cover = "", 0
    for s, e, t in labels:
        cover = min(e, end) - max(s, start)
        if cover > best_cover:
            best, best_cover = t, cover
    return best


class PrimitiveDataset:
    """Windows of features over labelled motions (+ mirrored copies); items are numpy, torch-collatable."""

    def __init__(self, motions: Sequence[Motion], config: PrimitiveConfig | None = None):
        self.config = cfg = config or PrimitiveConfig()
        self.representation = rep = get_representation(cfg.representation)
        if cfg.canonical_side and not cfg.mirror:
            raise ValueError("canonical_side needs mirror=True (the left-side windows come from the mirror copies)")
        clips = list(motions)
        if cfg.mirror:
            clips += [mirror_motion(m) for m in motions]
        self.clip_features: list[np.ndarray] = []
        self.clip_sources: list[str] = []
        self.clip_labels: list[list] = []
        index, texts = [], []
        for motion in clips:
            if motion.num_frames - 1 < cfg.window:
                continue
            feats = rep.encode(motion)
            c = len(self.clip_features)
            self.clip_features.append(feats.astype(np.float32))
            self.clip_sources.append(motion.source)
            self.clip_labels.append(motion.labels)
            for start in range(0, len(feats) - cfg.window + 1, cfg.stride):
                window_texts = tuple(
                    primitive_text(
                        motion.labels,
                        start + k * cfg.future + cfg.history,
                        start + (k + 1) * cfg.future + cfg.history,
                    )
                    for k in range(cfg.num_primitives)
                )
                index.append((c, start))
                texts.append(window_texts)
        self.index = np.array(index, dtype=np.int64).reshape(-1, 2)
        self.texts: list[tuple[str, ...]] = texts

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict:
        c, start = self.index[i]
        return {
            "features": self.clip_features[c][start : start + self.config.window],
            "texts": self.texts[i],
        }

    def all_features(self) -> np.ndarray:
        return np.concatenate(self.clip_features) if self.clip_features else np.zeros((0, self.representation.dim))

    def stats(self, std_floor: float | None = None) -> FeatureStats:
        """Normalisation statistics over every feature frame of this dataset (compute on train only).

        Window-relative representations (beyondmimic) are measured as the model sees them: over
        primitives (history + future frames, every ``future`` frames) each rebased to its first frame."""
        rep = self.representation
        if not rep.window_relative:
            return FeatureStats.compute(self.all_features(), std_floor)
        n, step = self.config.history + self.config.future, self.config.future
        wins = [rep.rebase(f[s : s + n]) for f in self.clip_features for s in range(0, len(f) - n + 1, step)]
        return FeatureStats.compute(np.concatenate(wins) if wins else np.zeros((0, rep.dim)), std_floor)

    def summary(self) -> dict:
        frames = sum(len(f) + 1 for f in self.clip_features)
        label_frames: Counter = Counter()
        for labels in self.clip_labels:
            for s, e, t in labels:
                label_frames[t] += e - s
        prim_texts = Counter(t for ts in self.texts for t in ts)
        fps = 50.0
        return {
            "clips": len(self.clip_features),
            "sources": len(set(self.clip_sources)),
            "frames": frames,
            "hours": frames / fps / 3600,
            "samples": len(self),
            "label_hours": {t: n / fps / 3600 for t, n in label_frames.most_common()},
            "primitive_texts": dict(prim_texts.most_common()),
        }


def build_datasets(motions_or_folder, config: PrimitiveConfig | None = None, save_to=None):
    """(train, val, stats): split by source before mirroring; stats from the train split.

    ``save_to`` (a folder) receives ``feature_stats.npz`` and ``dataset_summary.json`` beside the run.
    """
    config = config or PrimitiveConfig()
    motions = (
        load_motion_folder(motions_or_folder) if isinstance(motions_or_folder, (str, Path)) else list(motions_or_folder)
    )
    train_m, val_m = split_by_source(motions, config.val_fraction)
    train, val = PrimitiveDataset(train_m, config), PrimitiveDataset(val_m, config)
    if len(train) == 0:
        raise MotionError(f"no training samples: every clip is shorter than {config.window + 1} frames")
    stats = train.stats()
    if save_to is not None:
        save_to = Path(save_to)
        stats.save(save_to / "feature_stats.npz")
        summary = {
            "train": train.summary(),
            "val": val.summary(),
            "val_sources": sorted(set(val.clip_sources)),
        }
        text = json.dumps(summary, indent=2)
        atomic_write(save_to / "dataset_summary.json", lambda tmp: Path(tmp).write_text(text))
    return train, val, stats

"""The model's rest pose: the stillest standing moment of its training data, a possible first history."""

from __future__ import annotations

import numpy as np


def rest_history(dataset, text: str = "stand", history: int = 2, context: int = 25) -> list | None:
    """Raw feature frames of the stillest moment of the ``text`` spans of a PrimitiveDataset (None if none);
    rebased to their first frame for window-relative representations.

    Stillest = least feature change (per-dimension std units) over +-``context`` frames, so the stream
    starts from someone standing, not from a pause inside a walk; spans that open a clip are used only if
    there are no others (the calibration T-pose at the start of mocap takes is still too, with arms out)."""
    rep = getattr(dataset, "representation", None)
    feats_all = [f for f, labels in zip(dataset.clip_features, dataset.clip_labels, strict=True) if labels]
    scale = np.concatenate(feats_all).std(0) + 1e-6 if feats_all else None
    best: dict[bool, tuple[float, np.ndarray]] = {}
    for feats, labels in zip(dataset.clip_features, dataset.clip_labels, strict=True):
        for s, e, t in labels:
            if t != text or e - s <= history + 2:
                continue
            c = max(1, min(context, (e - s - history) // 2))
            change = np.abs(np.diff(feats[s:e], axis=0) / scale).mean(1)
            energy = np.convolve(change, np.ones(2 * c) / (2 * c), mode="valid")
            i = int(np.argmin(energy))
            at_start = s == 0
            if at_start not in best or energy[i] < best[at_start][0]:
                mid = min(s + i + c, e - history)
                best[at_start] = (float(energy[i]), feats[mid : mid + history])
    if not best:
        return None
    frames = best.get(False, best.get(True))[1]
    if rep is not None and rep.window_relative:
        frames = rep.rebase(frames)
    return frames.tolist()

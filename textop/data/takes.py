"""Stop-gap labels for training before the labelled corpus exists: LAFAN1 take names -> text, plus
'stand' where the body is still for at least a second (the take labels alone teach no standing)."""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np

from textop.motion.motion import Motion, MotionError, load_motion, save_motion

log = logging.getLogger(__name__)

TAKE_TEXT = {
    "walk": "walk", "run": "run", "sprint": "sprint", "dance": "dance", "fightandsports": "fight and sports",
    "fight": "fight", "fallandgetup": "fall and get up", "jumps": "jump", "aiming": "aim", "ground": "crawl",
    "obstacles": "walk over obstacles", "push": "push", "pushandstumble": "stumble",
}  # fmt: skip


def take_text(name: str) -> str | None:
    """'walk2_subject1' -> 'walk'; None for names that are not a known LAFAN1 take."""
    m = re.match(r"([A-Za-z]+)\d*_", Path(name).stem + "_")
    return TAKE_TEXT.get(m.group(1).lower()) if m else None


def still_spans(motion: Motion, min_seconds: float = 1.0, max_root_speed: float = 0.15,
                max_joint_speed: float = 0.35) -> list[tuple[int, int]]:  # fmt: skip
    """Frame spans where root speed (m/s) and mean joint speed (rad/s), smoothed over 0.2 s, stay low."""
    fps = motion.fps
    v = np.linalg.norm(np.diff(motion.root_pos[:, :2], axis=0), axis=1) * fps
    w = np.abs(np.diff(motion.dof_pos, axis=0)).mean(axis=1) * fps
    k = max(1, int(0.2 * fps))
    ker = np.ones(k) / k
    still = (np.convolve(v, ker, "same") < max_root_speed) & (np.convolve(w, ker, "same") < max_joint_speed)
    still &= motion.root_pos[1:, 2] > 0.6  # upright, not lying on the floor
    spans, start = [], None
    for i, s in enumerate(np.append(still, False)):
        if s and start is None:
            start = i
        elif not s and start is not None:
            if i - start >= min_seconds * fps:
                spans.append((start, i))
            start = None
    return spans


def label_takes(motion: Motion, text: str) -> list[tuple[int, int, str]]:
    """The take text everywhere except still spans, which become 'stand'."""
    labels, pos = [], 0
    for s, e in still_spans(motion):
        if s > pos:
            labels.append((pos, s, text))
        labels.append((s, e, "stand"))
        pos = e
    if pos < motion.num_frames:
        labels.append((pos, motion.num_frames, text))
    return labels


def write_labelled_takes(files, out_dir) -> list[Path]:
    """Labelled copies of LAFAN1-G1 textop motions (keeps 'source'); unknown take names are skipped."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for f in files:
        text = take_text(Path(f).name)
        if text is None:
            log.debug("skip %s: not a LAFAN1 take name", f)
            continue
        try:
            m = load_motion(f)
        except MotionError as e:
            log.error("%s", e)
            continue
        m.labels = label_takes(m, text)
        m.validate()
        dst = out_dir / Path(f).name
        save_motion(m, dst)
        stand = sum(e - s for s, e, t in m.labels if t == "stand") / m.fps
        log.info("%s: %r, %.0f s, %.1f s stand", dst.name, text, m.duration, stand)
        written.append(dst)
    return written

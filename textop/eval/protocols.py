"""Generation evaluation protocols of the paper, on our data.

Segment level: validation label spans chunked to <= 200 frames; each is regenerated from its text,
starting from the real motion's first frames, and compared with the real chunks in the evaluator's
space (FID, Diversity, R@1/2/3 in batches of 32, MM-Dist). Transition level: consecutive label pairs
(A then B); the generator plays A for A's duration then B, and the +-15 frames around the switch are
scored (FID/Diversity against the real transitions, Peak Jerk and Area Under Jerk of the body positions
against the dataset's jerk level). The "Dataset" rows score real against real. Every number is the
mean and 95 % CI over replications with fixed seeds.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from textop.eval import metrics as M
from textop.motion.features import motion_to_features
from textop.motion.motion import Motion
from textop.robot import fk_mujoco

log = logging.getLogger(__name__)
TRANSITION_HALF = 15


@dataclass
class Segment:
    motion: Motion  # the real chunk (labelled)
    text: str


@dataclass
class Transition:
    first: Motion  # real frames of label A ending at the switch
    text_a: str
    text_b: str
    frames_b: int  # how long B plays after the switch
    real_window: Motion  # real frames [switch - 15, switch + 15)


def segments(motions, max_frames: int = 200, min_frames: int = 30) -> list[Segment]:
    out = []
    for m in motions:
        for s, e, text in m.labels:
            for a in range(s, e - min_frames, max_frames):
                b = min(e, a + max_frames + 1)
                if b - a - 1 >= min_frames:
                    out.append(Segment(m.slice(a, b), text))
    return out


def transitions(motions, half: int = TRANSITION_HALF, min_span: int = 30) -> list[Transition]:
    """Label switches with at least ``min_span`` frames of each side."""
    out = []
    for m in motions:
        labels = sorted(m.labels)
        for (s1, e1, t1), (s2, e2, t2) in zip(labels, labels[1:], strict=False):
            if t1 == t2 or s2 != e1 or e1 - s1 < min_span or e2 - s2 < min_span:
                continue
            first = m.slice(max(s1, e1 - 200), e1)
            out.append(Transition(first, t1, t2, min(e2 - s2, 200), m.slice(e1 - half, e1 + half)))
    return out


HISTORY_FRAMES = 2


def _generate(generator, initial: Motion, schedule: list[tuple[str, int]], seed: int) -> Motion:
    """Reset on the real start, then step each (text, frames) — frames rounded up to primitives.

    The reset reads frames 0..2 (two history features reach frame 2) and the first primitive starts
    at frame 2 itself, so the result is real frames 0, 1 followed by the generated ones.
    """
    generator.reset(initial.slice(0, HISTORY_FRAMES + 1), seed=seed)
    parts = [initial.slice(0, HISTORY_FRAMES)]
    for text, frames in schedule:
        n = 0
        while n < frames:
            p = generator.step(text)
            parts.append(p.motion)
            n += p.motion.num_frames
    cat = lambda k: np.concatenate([getattr(p, k) for p in parts])  # noqa: E731
    return Motion(fps=50.0, root_pos=cat("root_pos"), root_quat=cat("root_quat"), dof_pos=cat("dof_pos"),
                  source="generated")  # fmt: skip


def _body_positions(motions: list[Motion]) -> np.ndarray:
    return np.stack([fk_mujoco(m.root_pos, m.root_quat, m.dof_pos)[0] for m in motions])


@dataclass
class GenerationResult:
    segment: dict = field(default_factory=dict)  # metric -> (mean, ci)
    transition: dict = field(default_factory=dict)
    dataset_segment: dict = field(default_factory=dict)
    dataset_transition: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    jerk_curves: dict = field(default_factory=dict)  # name -> mean per-frame jerk around the switch


def _fid(x, y) -> float:
    """FID, or NaN when either set is too small to fit a Gaussian (reported as '–')."""
    return M.fid(x, y) if min(len(x), len(y)) >= 2 else float("nan")


def _text_motion_scores(ev, real_emb, gen_emb, texts, seed) -> dict:
    t = ev.embed_texts(texts)
    out = {
        "FID": _fid(real_emb, gen_emb),
        "Diversity": M.diversity(gen_emb, seed=seed) if len(gen_emb) >= 2 else float("nan"),
        "MM-Dist": M.mm_dist(t, gen_emb),
    }
    if len(texts) >= M.R_PRECISION_BATCH:
        r = M.r_precision(t, gen_emb, seed=seed)
        out.update({"R@1": r[0], "R@2": r[1], "R@3": r[2]})
    return out


FOOT_KEYS = {"swing clr.": "swing_clearance_cm", "swing p10": "swing_clearance_p10_cm", "skate": "skating_cm_s",
             "penetr.": "penetration_cm", "float %": "floating_pct"}  # fmt: skip


def foot_scores(motions: list[Motion]) -> dict:
    """Median over motions of the foot figures (textop.motion.contacts), under the report's column names."""
    from textop.motion.contacts import foot_metrics, summarize_foot_metrics

    med = summarize_foot_metrics([foot_metrics(m.root_pos, m.root_quat, m.dof_pos, m.fps) for m in motions])
    return {col: med[key] for col, key in FOOT_KEYS.items()}


def _summarise(reps: list[dict]) -> dict:
    keys = reps[0].keys()
    return {k: M.mean_ci([r[k] for r in reps]) for k in keys}


def evaluate_generation(generator, evaluator, val_motions, replications: int = 3, seed: int = 0,
                        max_segments: int | None = None, progress: bool = True) -> GenerationResult:  # fmt: skip
    """Run both protocols; real-vs-real rows use two disjoint random halves of the real set."""
    from tqdm import tqdm

    segs = segments(val_motions)
    trans = transitions(val_motions)
    if max_segments:
        rng = np.random.default_rng(seed)
        segs = [segs[i] for i in sorted(rng.choice(len(segs), min(max_segments, len(segs)), replace=False))]
        trans = trans[:max_segments]
    res = GenerationResult(counts={"segments": len(segs), "transitions": len(trans)})
    real_seg = evaluator.embed_motions([motion_to_features(s.motion)[0] for s in segs])
    seg_texts = [s.text for s in segs]
    real_pos = _body_positions([t.real_window for t in trans]) if trans else None
    j_avg = M.dataset_jerk_level(real_pos) if trans else float("nan")
    real_tr = evaluator.embed_motions([motion_to_features(t.real_window)[0] for t in trans]) if trans else None
    real_feet = foot_scores([s.motion for s in segs])
    seg_reps, tr_reps, ds_seg, ds_tr = [], [], [], []
    curves = []
    for r in range(replications):
        s = seed + r
        gen = [_generate(generator, x.motion, [(x.text, x.motion.num_frames - HISTORY_FRAMES)], s * 100003 + i)
               for i, x in enumerate(tqdm(segs, desc=f"segments rep {r}", disable=not progress))]  # fmt: skip
        gen_emb = evaluator.embed_motions([motion_to_features(g.slice(0, min(g.num_frames, 201)))[0] for g in gen])
        seg_reps.append(_text_motion_scores(evaluator, real_seg, gen_emb, seg_texts, s) | foot_scores(gen))
        a, b = half_split(len(segs), s)
        ds_seg.append(_text_motion_scores(evaluator, real_seg[a], real_seg[b],
                                          [seg_texts[i] for i in b], s) | real_feet)  # fmt: skip
        if trans:
            windows = []
            for i, t in enumerate(tqdm(trans, desc=f"transitions rep {r}", disable=not progress)):
                frames_a = t.first.num_frames - HISTORY_FRAMES
                g = _generate(generator, t.first, [(t.text_a, frames_a), (t.text_b, TRANSITION_HALF)], s * 100003 + i)
                switch = HISTORY_FRAMES + int(np.ceil(frames_a / generator.future_len)) * generator.future_len
                windows.append(g.slice(switch - TRANSITION_HALF, switch + TRANSITION_HALF))
            pos = _body_positions(windows)
            emb = evaluator.embed_motions([motion_to_features(w)[0] for w in windows])
            div = M.diversity(emb, seed=s) if len(emb) >= 2 else float("nan")
            tr_reps.append({"FID": _fid(real_tr, emb), "Diversity": div,
                            "PJ": M.peak_jerk(pos), "AUJ": M.area_under_jerk(pos, j_avg)})  # fmt: skip
            curves.append(M.jerk_curve(pos).mean(0))
            ha, hb = half_split(len(trans), s)
            ds_tr.append({"FID": _fid(real_tr[ha], real_tr[hb]),
                          "Diversity": M.diversity(real_tr, seed=s) if len(real_tr) >= 2 else float("nan"),
                          "PJ": M.peak_jerk(real_pos), "AUJ": M.area_under_jerk(real_pos, j_avg)})  # fmt: skip
    res.segment, res.dataset_segment = _summarise(seg_reps), _summarise(ds_seg)
    if trans:
        res.transition, res.dataset_transition = _summarise(tr_reps), _summarise(ds_tr)
        res.jerk_curves = {"generated": np.mean(curves, axis=0), "dataset": M.jerk_curve(real_pos).mean(0),
                           "j_avg": j_avg}  # fmt: skip
    return res


def half_split(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    p = np.random.default_rng(seed).permutation(n)
    return p[: n // 2], p[n // 2 :]

"""A fixed per-skill evaluation for learning curves: Succ and MPJPE on the same clips of bow, squat, kick, jump/hop,
walk and run at every evaluation of a run (DR on), so a curve answers "which whole-body skill improved".

Clips are picked once from a corpus by their label text (``textop data build``'s manifest: each clip's ``text``),
deterministically (sorted names, evenly spaced), cut to their first ``window_s`` seconds and saved into the run
folder (``skill_eval/``), so a resumed run, or a later session, evaluates exactly the same motions.

The corpus has no clip labelled squat or crouch: "squat" uses the closest ones, PBHC's "hold a horse stance"
(a deep, wide squat held) and "punch from a horse stance".
"""

from __future__ import annotations

import json
import logging
import os
import re
from pathlib import Path

import numpy as np

from textop.motion import Motion, load_motion, save_motion
from textop.motion.motion import atomic_write

log = logging.getLogger(__name__)

# skill -> label words (a clip's text matches when it contains one of them as a word sequence)
SKILLS: dict[str, tuple[str, ...]] = {
    "bow": ("bow",),
    "squat": ("squat", "crouch", "horse stance"),
    "kick": ("kick",),
    "jump": ("jump", "hop"),
    "walk": ("walk",),
    "run": ("run", "sprint"),
}
FOLDER = "skill_eval"


def skill_of(text: str) -> str | None:
    """The first skill whose words occur in ``text`` (word-bounded, so "bow" is not "elbow")."""
    words = " " + re.sub(r"[^a-z]+", " ", text.lower()) + " "
    for skill, keys in SKILLS.items():
        if any(f" {k} " in words or f" {k}s " in words for k in keys):
            return skill
    return None


def select_clips(corpus: str | os.PathLike, per_skill: int = 2, window_s: float = 10.0,
                 min_s: float = 2.0) -> list[tuple[str, str, Motion]]:  # fmt: skip
    """(skill, name, Motion) for ``per_skill`` clips of each skill found in the corpus manifest (original, not
    mirrored clips), evenly spaced over the sorted candidates; skills with no clip are logged and left out."""
    corpus = Path(corpus)
    manifest = json.loads((corpus / "manifest.json").read_text())
    out = []
    for skill in SKILLS:
        cands = sorted((c for c in manifest if skill_of(c.get("text", "")) == skill and c["seconds"] >= min_s),
                       key=lambda c: (c["group"], c["name"]))  # fmt: skip
        if not cands:
            log.warning("skill eval: no clip labelled %s in %s", skill, corpus)
            continue
        picks = np.unique(np.linspace(0, len(cands) - 1, min(per_skill, len(cands))).round().astype(int))
        for i in picks:
            c = cands[int(i)]
            m = load_motion(corpus / c["outputs"]["clip"])
            n = min(m.num_frames, int(round(window_s * m.fps)))
            out.append((skill, f"{skill}__{c['name']}", m.slice(0, n)))
    if not out:
        raise ValueError(f"no clip of any skill ({', '.join(SKILLS)}) in {corpus}")
    return out


def save_clips(run: str | os.PathLike, clips: list[tuple[str, str, Motion]]) -> Path:
    folder = Path(run) / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    for _, name, m in clips:
        save_motion(m, folder / f"{name}.npz")
    index = [{"skill": s, "name": n, "frames": m.num_frames} for s, n, m in clips]
    atomic_write(folder / "clips.json", lambda tmp: Path(tmp).write_text(json.dumps(index, indent=1)))
    return folder


def load_clips(run: str | os.PathLike) -> list[tuple[str, str, Motion]]:
    folder = Path(run) / FOLDER
    index = json.loads((folder / "clips.json").read_text())
    return [(e["skill"], e["name"], load_motion(folder / f"{e['name']}.npz")) for e in index]


class SkillEval:
    """The trainer's evaluator (``train(..., evaluator=)``): every ``every`` iterations, Succ / MPJPE / falls over
    all clips (``eval_succ``, ``eval_mpjpe``, ``eval_g_mpjpe``: the drift too, ``eval_falls``) and per skill
    (``eval_<skill>_succ``, ``eval_<skill>_mpjpe``), DR on with a fixed seed, the actor driven as it deploys
    (``actor_driver``)."""

    baseline = True  # the trainer also evaluates a new run before its first update (it -1: e.g. the zero-shot wbt)

    def __init__(self, clips: list[tuple[str, str, Motion]], every: int, seed: int = 0):
        if not clips:
            raise ValueError("SkillEval needs clips")
        self.clips, self.every, self.seed = clips, every, seed

    @classmethod
    def for_run(cls, run, corpus=None, every: int = 100, per_skill: int = 2, seed: int = 0) -> SkillEval:
        """The run's saved clips if it has them (a resumed run), else picked from ``corpus`` and saved."""
        if (Path(run) / FOLDER / "clips.json").is_file():
            return cls(load_clips(run), every, seed)
        if corpus is None:
            raise FileNotFoundError(f"{run} has no {FOLDER}/ yet: give the corpus to pick the skill clips from")
        clips = select_clips(corpus, per_skill)
        save_clips(run, clips)
        log.info("skill eval: %s", ", ".join(n for _, n, _ in clips))
        return cls(clips, every, seed)

    def due(self, it: int) -> bool:
        return self.every > 0 and (it + 1) % self.every == 0

    def run_driver(self, driver) -> dict:
        from textop.tracker import metrics as M
        from textop.tracker.evaluate import run_policy

        results, _, _ = run_policy(driver, [(n, m) for _, n, m in self.clips], dr=True, seed=self.seed)
        per = [M.clip_metrics(p, r, fell) for _, p, r, fell in results]
        row = M.eval_row(M.summarize(per))
        for skill in dict.fromkeys(s for s, _, _ in self.clips):
            mine = [c for (s, _, _), c in zip(self.clips, per, strict=True) if s == skill]
            so = M.summarize(mine)
            row[f"eval_{skill}_succ"], row[f"eval_{skill}_mpjpe"] = float(so["succ"]), float(so["mpjpe"])
        return row

    def __call__(self, alg, cfg) -> dict:
        from textop.tracker.evaluate import actor_driver

        return self.run_driver(actor_driver(alg.actor, cfg))

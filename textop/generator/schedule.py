"""Text schedules ("stand:2, walk forward:4") and generated text streams: parsing with clear errors and a cap,
running a schedule through a StreamingGenerator, and random schedules for training/evaluation streams."""

from __future__ import annotations

import math

import numpy as np

from textop.errors import UsageError
from textop.generator.stream import StreamingGenerator
from textop.motion.motion import Motion


# -------------------------------------------------------------------- text schedules
class TextScheduleError(UsageError, ValueError):
    pass


MAX_SCHEDULE_S = 3600.0  # a longer script is almost surely a typo ("walk:100000" is 28 h of generation)


def parse_schedule(spec: str, max_seconds: float | None = MAX_SCHEDULE_S) -> list[tuple[str, float]]:
    """'stand:2, walk forward:4' -> [('stand', 2.0), ('walk forward', 4.0)] (seconds > 0, in total at most
    ``max_seconds``; None: no cap)."""
    out = []
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        text, sep, secs = part.rpartition(":")
        if not sep or not text.strip():
            raise TextScheduleError(f"expected 'text:seconds', got {part!r}")
        try:
            s = float(secs)
        except ValueError:
            raise TextScheduleError(f"bad duration {secs!r} in {part!r}") from None
        if not math.isfinite(s) or s <= 0:
            raise TextScheduleError(f"duration must be > 0 s, got {secs!r} in {part!r}")
        out.append((text.strip(), s))
    if not out:
        raise TextScheduleError("empty text schedule")
    total = sum(d for _, d in out)
    if max_seconds is not None and total > max_seconds:
        raise TextScheduleError(f"the schedule lasts {total:g} s, more than the {max_seconds:g} s allowed "
                                f"(--max-seconds raises it)")  # fmt: skip
    return out


def generate_schedule(gen: StreamingGenerator, schedule, initial: Motion | None = None) -> tuple[Motion, float]:
    """Run a text schedule from reset; returns the labelled Motion and mean ms per primitive."""
    gen.reset(initial)
    parts, labels, times, n = [], [], [], 0
    for text, secs in schedule:
        steps = max(1, round(secs * 50.0 / gen.future_len))
        start = n
        for _ in range(steps):
            p = gen.step(text)
            parts.append(p.motion)
            times.append(p.ms)
            n += p.motion.num_frames
        labels.append((start, n, text))
    cat = lambda k: np.concatenate([getattr(p, k) for p in parts])  # noqa: E731
    motion = Motion(fps=50.0, root_pos=cat("root_pos"), root_quat=cat("root_quat"), dof_pos=cat("dof_pos"),
                    contacts=cat("contacts"), labels=labels, source="textop generate")  # fmt: skip
    return motion, float(np.mean(times[1:] if len(times) > 1 else times))


# Named text sets for generated training/evaluation streams (`textop gen streams --texts`), of the bundled model's
# own training texts (a text it was not trained on is sampled from its bare embedding, not as the runtime reads it).
TEXT_SETS: dict[str, tuple[str, ...]] = {
    "gestures": ("stand", "wave right hand", "wave left hand", "wave both hands", "bow", "raise up left hand",
                 "raise up right hand", "beckon someone over", "wave goodbye", "guide the way with an arm", "stand"),
    "moves": ("walk", "turn left", "turn right", "walk backwards"),
    # what the runtime's whole-body commands sample (the paraphrase grammar maps squats and crouches to the horse
    # stance): tracker training data for the poses the corpus has few of, deep squats above all
    "whole-body": ("stand", "bow", "bow proudly", "bow tiredly", "hold a horse stance", "punch from a horse stance",
                   "kick", "do a side kick", "hop on one foot", "jump forward", "stand"),
}  # fmt: skip


def random_schedules(count: int, texts, rng: np.random.Generator, commands: int = 5, seconds: float | None = None,
                     every_other=None) -> list[list[tuple[str, float]]]:  # fmt: skip
    """``count`` schedules of commands lasting 2-5 s each, drawn from ``texts``: ``commands`` of them, or as many
    as fill ``seconds``; with ``every_other``, odd-numbered schedules draw from ``texts`` + ``every_other``."""
    out = []
    for i in range(count):
        pool = list(texts) + (list(every_other) if every_other and i % 2 else [])
        sched: list[tuple[str, float]] = []
        while (len(sched) < commands) if seconds is None else (sum(d for _, d in sched) < seconds - 1e-9):
            text, d = str(rng.choice(pool)), float(rng.uniform(2.0, 5.0))
            if seconds is not None:
                d = max(min(d, seconds - sum(x for _, x in sched)), 0.32)
            sched.append((text, d))
        out.append(sched)
    return out


def random_text_streams(model, count: int, seconds: float, seed: int = 0, texts=None) -> list[tuple[str, Motion]]:
    """``count`` generated motions of ``seconds`` each, commands drawn uniformly from ``texts`` (default: every
    text the model was trained on), 2-5 s each: what a tracking benchmark on generated motion runs."""
    texts = list(texts or model.meta.get("texts") or [])
    if not texts:
        raise ValueError("the model lists no training texts; pass texts")
    schedules = random_schedules(count, texts, np.random.default_rng(seed), seconds=seconds)
    return [(f"stream{k}", generate_schedule(StreamingGenerator(model, seed=seed * 1000 + k), sched)[0])
            for k, sched in enumerate(schedules)]  # fmt: skip

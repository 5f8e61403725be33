"""Kinematic judges: does a motion do what a command asked? One rule per behaviour, read off the G1's root path,
heading, pelvis height, wrist and ankle heights (forward kinematics) and waist, over the span the command ran.

Used by the vocabulary benchmark (``bench/generator.py --vocabulary``): "walk forward" must travel forward,
"raise your left hand" must raise the left wrist above the right, "stand still" must stay put. Thresholds are
for the 4-s spans of that benchmark (a command after 1 s of "stand").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from textop.geometry import quat_to_euler
from textop.motion.motion import Motion


@dataclass(frozen=True)
class Span:
    """What the judges read of frames [start, end) of a motion."""

    seconds: float
    forward: float  # m along the heading at the start of the span
    left: float  # m to the left of it
    yaw: float  # rad of heading change (unwrapped, + = left)
    speed: float  # mean planar speed, m/s
    pelvis_rise: float  # m: highest pelvis over the span's median pelvis height
    pelvis_drop: float  # m: lowest pelvis under its height where the span begins
    lean: float  # rad: largest forward lean of the torso (root pitch + waist pitch)
    wrists: np.ndarray  # (T, 2) left/right wrist height above the pelvis, m
    foot_lift: float = 0.0  # m: largest height of one ankle above the other (a kick; walking steps lift ~0.1)

    @classmethod
    def of(cls, motion: Motion, start: int = 0, end: int | None = None) -> Span:
        from textop.robot import limb_heights, torso_lean

        m = motion.slice(start, end or motion.num_frames)
        yaw = np.unwrap(quat_to_euler(m.root_quat)[2])
        d = m.root_pos[-1, :2] - m.root_pos[0, :2]
        c, s = np.cos(yaw[0]), np.sin(yaw[0])
        steps = np.linalg.norm(np.diff(m.root_pos[:, :2], axis=0), axis=1)
        seconds = (m.num_frames - 1) / m.fps
        z = m.root_pos[:, 2]
        wrists, ankles = limb_heights(m.root_pos, m.root_quat, m.dof_pos)
        return cls(seconds=seconds, forward=float(c * d[0] + s * d[1]), left=float(-s * d[0] + c * d[1]),
                   yaw=float(yaw[-1] - yaw[0]), speed=float(steps.sum() / max(seconds, 1e-9)),
                   pelvis_rise=float(z.max() - np.median(z)), pelvis_drop=float(z[0] - z.min()),
                   lean=float(torso_lean(m.root_quat, m.dof_pos).max()),
                   wrists=wrists, foot_lift=float(np.abs(ankles[:, 0] - ankles[:, 1]).max()))  # fmt: skip


def _hand(span: Span, side: int) -> bool:
    w = span.wrists
    other = 1 - side
    return float((w[:, side] - w[:, other]).mean()) >= 0.05 and float(w[:, side].max()) >= 0.15


JUDGES: dict[str, Callable[[Span], bool]] = {
    "forward": lambda s: s.forward >= 0.8 and abs(s.left) < s.forward and s.speed < 1.3,
    "backward": lambda s: s.forward <= -0.4 and abs(s.left) < -s.forward,
    "still": lambda s: np.hypot(s.forward, s.left) < 0.3 and abs(s.yaw) < np.radians(30),
    "left_hand_up": lambda s: _hand(s, 0),
    "right_hand_up": lambda s: _hand(s, 1),
    "both_hands_up": lambda s: float(s.wrists.mean(0).min()) >= 0.05 and float(s.wrists.max(0).min()) >= 0.2,
    "turn_left": lambda s: s.yaw >= np.radians(45),
    "turn_right": lambda s: s.yaw <= -np.radians(45),
    "fast": lambda s: s.speed >= 1.3,
    "sideways_left": lambda s: s.left >= 0.4 and s.left > abs(s.forward),
    "forward_left": lambda s: s.forward >= 0.5 and 0.2 <= s.left < s.forward and abs(s.yaw) < np.radians(45),
    "jump": lambda s: s.pelvis_rise >= 0.08,
    "bow": lambda s: s.lean >= np.radians(30) and np.hypot(s.forward, s.left) < 0.6,
    "low": lambda s: s.pelvis_drop >= 0.15 and np.hypot(s.forward, s.left) < 0.6,
    "kick": lambda s: s.foot_lift >= 0.25 and np.hypot(s.forward, s.left) < 0.8,
}
RULES = {
    "forward": "travels >= 0.8 m forward in 4 s, more forward than sideways, slower than a run",
    "backward": "travels >= 0.4 m backward, more backward than sideways",
    "still": "moves < 0.3 m and turns < 30 deg",
    "left_hand_up": "left wrist above the right by >= 5 cm on average and >= 15 cm above the pelvis at its highest",
    "right_hand_up": "the same for the right wrist",
    "both_hands_up": "both wrists above the pelvis on average and >= 20 cm above it at their highest",
    "turn_left": "heading turns >= 45 deg to the left",
    "turn_right": "heading turns >= 45 deg to the right",
    "fast": "mean speed >= 1.3 m/s",
    "sideways_left": "travels >= 0.4 m to the left, more than forward or back",
    "forward_left": "travels >= 0.5 m forward and >= 0.2 m (less than forward) to the left, turning < 45 deg",
    "jump": "pelvis rises >= 8 cm above its median height",
    "bow": "torso leans forward >= 30 deg (root + waist pitch) without walking off",
    "low": "pelvis drops >= 15 cm below its height at the start, without walking off",
    "kick": "one ankle rises >= 25 cm above the other, without walking off (< 0.8 m)",
}


def judge(behaviour: str, motion: Motion, start: int = 0, end: int | None = None) -> bool:
    if behaviour not in JUDGES:
        raise ValueError(f"unknown behaviour {behaviour!r}; known: {', '.join(JUDGES)}")
    return bool(JUDGES[behaviour](Span.of(motion, start, end)))


def read_vocabulary(path) -> list[tuple[str, str]]:
    """(behaviour, phrase) rows of a tab-separated file; '#' lines are comments."""
    from pathlib import Path

    rows = []
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split("\t")
        if len(parts) != 2 or parts[0] not in JUDGES or not parts[1].strip():
            raise ValueError(f"{path}:{n}: expected 'behaviour<TAB>phrase' with a behaviour of {', '.join(JUDGES)}")
        rows.append((parts[0], parts[1].strip()))
    return rows


def held_out(path) -> bool:
    """Whether a vocabulary file declares itself held out: its first line begins "# Held out" (written after the
    changes it could have shaped, used for nothing else). Any other file was run while the paraphrase grammar and
    the knobs were tuned, so every phrasing in it counts as taught."""
    from pathlib import Path

    first = next((line for line in Path(path).read_text().splitlines() if line.strip()), "")
    return first.lower().startswith("# held out")


def taught_phrasings(path, rows, model_texts=()) -> tuple[set[str], set[str]]:
    """(phrasings the paraphrase grammar or the model's training texts contain verbatim, the others any tuning saw:
    all of a file that is not held out, none of one that is). The robot and generator benchmarks both split by it."""
    from textop.text.paraphrase import GRAMMAR, paraphrases

    known = set(GRAMMAR) | {p for k in GRAMMAR for p in paraphrases(k)} | set(model_texts)
    grammar = {p for _, p in rows if p in known}
    tuned = set() if held_out(path) else {p for _, p in rows} - grammar
    return grammar, tuned

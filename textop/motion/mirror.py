"""Left/right mirror augmentation: reflection through the sagittal (x-z) plane, for motion and text."""

from __future__ import annotations

import re

import numpy as np

from textop.robot.g1 import mirror_joints


def mirror_motion(motion):
    """Reflect y -> -y: root y negated, roll and yaw negated, joints swapped L/R with signs, contacts swapped."""
    from dataclasses import replace

    pos = motion.root_pos * np.array([1.0, -1.0, 1.0])
    quat = motion.root_quat * np.array([1.0, -1.0, 1.0, -1.0])  # M R M with M = diag(1,-1,1)
    dof = mirror_joints(motion.dof_pos)
    labels = [(s, e, mirror_text(t)) for s, e, t in motion.labels]
    return replace(
        motion,
        root_pos=pos,
        root_quat=quat,
        dof_pos=dof,
        contacts=motion.contacts[:, ::-1].copy(),
        labels=labels,
        source=motion.source,
    )


_SWAP = {"left": "right", "right": "left", "clockwise": "counterclockwise", "counterclockwise": "clockwise"}
# At a word start only ("leftward", "right-handed"), never inside words such as "bright" or "upright".
_PATTERN = re.compile(r"\b(counterclockwise|clockwise|left|right)", re.IGNORECASE)


def _match_case(src: str, dst: str) -> str:
    if src.isupper() and len(src) > 1:
        return dst.upper()
    if src[0].isupper():
        return dst[0].upper() + dst[1:]
    return dst


def mirror_text(text: str) -> str:
    """Swap left<->right (also inside words like 'leftward') and clockwise<->counterclockwise."""
    return _PATTERN.sub(lambda m: _match_case(m.group(0), _SWAP[m.group(0).lower()]), text)


def needs_mirror(text: str) -> bool:
    """True for a text that names only the left side (or counterclockwise): its canonical form is the
    mirrored text, which names the right side ('wave left hand' -> 'wave right hand')."""
    sides = {w.lower() for w in _PATTERN.findall(text)}
    return bool(sides) and sides <= {"left", "counterclockwise"}


def canonical_side(text: str) -> tuple[str, bool]:
    """(canonical text, mirrored?): left-only texts become their mirror image, the rest stay."""
    return (mirror_text(text), True) if needs_mirror(text) else (text, False)

"""Mapping tables (json data files): human skeleton roles -> joint names, and G1 IK task settings."""

from __future__ import annotations

import json
from functools import cache, lru_cache
from pathlib import Path

TABLE_DIR = Path(__file__).resolve().parent
SKELETONS = ("bandai", "cmu", "smpl")


@cache
def skeleton_table(name: str) -> dict:
    """The role -> joint-name table of a skeleton ('bandai', 'cmu', 'smpl')."""
    path = TABLE_DIR / f"{name}.json"
    if not path.is_file():
        raise KeyError(f"no mapping table for skeleton {name!r}; known: {', '.join(SKELETONS)}")
    return json.loads(path.read_text())


@lru_cache(maxsize=1)
def g1_targets() -> dict:
    return json.loads((TABLE_DIR / "g1_targets.json").read_text())


def detect_skeleton(joint_names) -> str:
    """The skeleton whose table's joints are all present ('' when none fits)."""
    names = set(joint_names)
    for name in SKELETONS:
        if set(skeleton_table(name)["roles"].values()) <= names:
            return name
    return ""

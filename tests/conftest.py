"""Shared fixtures: the real data beside the project (../shared/data), skipped cleanly when absent."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
# Exported samplers of the tests' throw-away models go to a temporary cache, not the user's.
os.environ.setdefault("TEXTOP_CACHE", tempfile.mkdtemp(prefix="textop_test_cache_"))

SHARED_DATA = Path(os.environ.get("TEXTOP_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not (SHARED_DATA / "g1_lafan1_unitree").is_dir():
        pytest.skip(f"real motion data not found at {SHARED_DATA} (set TEXTOP_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def walking_clip():
    """100 s of G1 walking (with turns and stands) from the bundled generator, seeded: a long realistic clip every
    checkout has, for the tests that need motion data but not a particular mocap clip."""
    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.schedule import generate_schedule
    from textop.generator.stream import StreamingGenerator

    gen = StreamingGenerator(MotionGenerator.load(bundled_model_path()), seed=7, backend="onnx")
    plan = [("walk", 30.0), ("turn left", 4.0), ("walk", 25.0), ("stand", 3.0), ("walk backwards", 6.0),
            ("walk", 32.0)]  # fmt: skip
    motion, _ = generate_schedule(gen, plan)
    motion.labels, motion.source = [], "bundled generator walk (seed 7)"
    return motion


@pytest.fixture(scope="session")
def lafan_walk(shared_data):
    """walk2_subject1 from LAFAN1-G1, imported to 50 Hz (a real walking clip)."""
    from textop.motion.io import read_motions

    return read_motions(shared_data / "g1_lafan1_unitree" / "walk2_subject1.csv.gz")[0][1]


# Tests that train something (trainer fixtures, resume checks) or drive a real browser: `-m "not slow"` is the
# fast lane while coding; CI and the README's test command run everything.
SLOW_FIXTURES = {"tiny_run", "trained", "tiny_config", "tiny_policy"}
SLOW_FILES = {"test_browser.py", "test_train.py", "test_report.py", "test_train_export.py", "test_signals.py"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())) or item.path.name in SLOW_FILES:
            item.add_marker(pytest.mark.slow)

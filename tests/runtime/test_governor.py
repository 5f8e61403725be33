"""The reference speed limit: primitives faster than the cap are shortened, slower ones pass untouched, and
consecutive primitives join without a jump."""

from types import SimpleNamespace

import numpy as np
import pytest
from helpers import synthetic_motion

from textop.generator.stream import default_pose_motion
from textop.motion.motion import Motion
from textop.robot import DEFAULT_DOF_POS
from textop.runtime.buffer import MotionBuffer
from textop.runtime.commands import CommandBoard
from textop.runtime.governor import SpeedGovernor
from textop.runtime.loop import GeneratorWorker


def _speeds(pos, fps=50.0):
    return np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1) * fps


def _governed(clip, cap, n=8):
    gov = SpeedGovernor(cap)
    gov.reset(clip.slice(0, 3))
    parts = [gov(clip.slice(a, a + n)) for a in range(3, clip.num_frames - n, n)]
    return gov, parts


def test_a_fast_reference_is_slowed_to_the_cap_without_a_jump_and_keeps_its_poses():
    clip = synthetic_motion(200)  # walks ~0.8-0.9 m/s while turning
    assert _speeds(clip.root_pos).min() > 0.75
    gov, parts = _governed(clip, 0.4)
    pos = np.concatenate([clip.root_pos[2:3]] + [p.root_pos for p in parts])
    for i, p in enumerate(parts):  # each primitive's mean speed is the cap
        assert np.linalg.norm(p.root_pos[-1, :2] - pos[8 * i, :2]) * 50 / 8 == pytest.approx(0.4, rel=1e-6)
    step = _speeds(pos)
    assert step.max() < 0.45 and step.min() > 0.35  # no jump where two primitives meet
    src = clip.slice(3, 3 + 8 * len(parts))
    done = np.concatenate([p.root_quat for p in parts]), np.concatenate([p.dof_pos for p in parts])
    assert np.allclose(np.abs((done[0] * src.root_quat).sum(-1)), 1.0) and np.allclose(done[1], src.dof_pos)
    assert np.allclose(pos[1:, 2], src.root_pos[:, 2])  # heights untouched
    assert gov.limited_frames == 8 * len(parts)


def test_a_reference_below_the_cap_passes_unchanged():
    clip = synthetic_motion(120)
    gov, parts = _governed(clip, 2.0)
    assert np.allclose(np.concatenate([p.root_pos for p in parts]), clip.root_pos[3 : 3 + 8 * len(parts)])
    assert gov.limited_frames == 0


class StraightWalker:
    """Walks +x at 1 m/s from wherever it is reset, 8 frames a step (the generator's contract)."""

    def reset(self, initial=None, seed=None):
        self.last = initial.root_pos[-1].copy()

    def step(self, text):
        pos = self.last + np.outer(np.arange(1, 9) / 50.0, [1.0, 0.0, 0.0])
        self.last = pos[-1].copy()
        quat, dof = np.tile([1.0, 0, 0, 0], (8, 1)), np.tile(DEFAULT_DOF_POS, (8, 1))
        return SimpleNamespace(motion=Motion(50.0, pos, quat, dof))


def _buffered(governor):
    buf = MotionBuffer()
    buf.reset(default_pose_motion(3))
    worker = GeneratorWorker(StraightWalker(), buf, CommandBoard(), lead_frames=48, governor=governor)
    while worker.produce():
        pass
    buf.drop_queued(keep=5)  # a text change: the generator restarts from the buffer's tail
    while worker.produce():
        pass
    return np.array([buf.frame(i)[0] for i in range(buf.end)])


def test_the_worker_caps_what_reaches_the_buffer_also_after_a_restart():
    assert np.allclose(_speeds(_buffered(None))[2:], 1.0)
    assert np.allclose(_speeds(_buffered(SpeedGovernor(0.5)))[2:], 0.5)


def test_the_cap_must_be_positive():
    with pytest.raises(ValueError, match="max_speed"):
        SpeedGovernor(0.0)


def _walk(direction: float, speed: float = 1.0, n: int = 11) -> Motion:
    """Frames walking at ``speed`` along ``direction`` (rad from the heading +x), heading fixed."""
    t = np.arange(n)[:, None] / 50.0
    pos = np.concatenate([speed * t * [np.cos(direction), np.sin(direction)], np.full((n, 1), 0.76)], axis=1)
    return Motion(50.0, pos, np.tile([1.0, 0, 0, 0], (n, 1)), np.tile(DEFAULT_DOF_POS, (n, 1)))


@pytest.mark.parametrize("direction, limit", [(0.0, 0.55), (np.pi, 0.30), (np.pi / 2, 0.20), (-np.pi / 2, 0.20)])
def test_the_envelope_limits_each_direction_to_what_the_controller_walks(direction, limit):
    from textop.runtime.governor import SpeedEnvelope

    gov = SpeedGovernor(0.55, SpeedEnvelope(forward=0.55, backward=0.30, sideways=0.20))
    clip = _walk(direction)
    gov.reset(clip.slice(0, 3))
    out = gov(clip.slice(3, 11))
    step = out.root_pos[-1, :2] - clip.root_pos[2, :2]
    assert np.linalg.norm(step) * 50 / 8 == pytest.approx(limit, rel=1e-6)
    assert np.degrees(np.arctan2(step[1], step[0])) == pytest.approx(np.degrees(direction), abs=1e-6)

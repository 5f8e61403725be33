"""The loop with small real parts: a generator that plays a clip, a PD controller, a kinematic robot."""

from types import SimpleNamespace

import numpy as np
from helpers import synthetic_motion

from textop.runtime.backend import JointCommand, RobotState
from textop.runtime.buffer import MotionBuffer
from textop.runtime.commands import CommandBoard
from textop.runtime.loop import ControlLoop, GeneratorWorker, LoopConfig


class ClipGenerator:
    """Plays a clip 8 frames per step; can be made to fail (a dead generator)."""

    def __init__(self, motion):
        self.motion, self.i, self.dead, self.resets = motion, 0, False, 0

    def reset(self, initial=None, seed=None):
        self.resets += 1

    def step(self, text):
        if self.dead:
            raise ConnectionError("generator gone")
        part = self.motion.slice(self.i % 300, self.i % 300 + 8)
        self.i += 8
        return SimpleNamespace(motion=part)


class Follow:
    """Joint-space PD to the current reference frame."""

    window = 5

    def reset(self, state, ref):
        pass

    def act(self, state, ref):
        return JointCommand(q=ref.dof_pos[0].copy(), kp=np.full(29, 50.0), kd=np.full(29, 1.0))


class KinematicRobot:
    """Joints jump to their targets each tick: enough to check the loop's plumbing."""

    def __init__(self):
        self.q = np.zeros(29)
        self.t = 0.0

    def start(self):
        pass

    def read_state(self):
        return RobotState(self.t, self.q.copy(), np.zeros(29), np.array([1.0, 0, 0, 0]), np.zeros(3))

    def send(self, cmd):
        self.q = cmd.q.copy()

    def advance(self, dt):
        self.t += dt

    def damp(self):
        pass

    def close(self):
        pass


def _loop(realtime=False):
    clip = synthetic_motion(400)
    buf = MotionBuffer()
    buf.reset(clip.slice(0, 3))
    board = CommandBoard()
    gen = ClipGenerator(clip)
    worker = GeneratorWorker(gen, buf, board, lead_frames=16)
    robot = KinematicRobot()
    return ControlLoop(worker, Follow(), robot, LoopConfig(realtime=realtime), advance=robot.advance), gen, board


def test_lockstep_run_follows_the_generated_reference():
    loop, gen, board = _loop()
    seen = []
    loop.hooks.append(lambda info: seen.append(info["ref"].dof_pos[0]))
    stats = loop.run(duration_s=1.0)
    assert stats.ticks == 50 and loop.buffer.underruns == 0
    assert np.allclose(loop.backend.q, seen[-1])
    assert gen.i >= 50


def test_text_change_reaches_the_robot_within_a_primitive():
    loop, gen, board = _loop()
    texts = []
    loop.hooks.append(lambda info: texts.append(info["ref"].texts[0]))

    def switch(t):
        if abs(t - 0.5) < 1e-9:
            board.submit("wave left hand")
        return False

    loop.run(duration_s=1.0, until=switch)
    from textop.runtime.buffer import BufferConfig

    first = texts.index("wave left hand")
    # after the frames kept on a text change (the tracker window + 3 ticks of slack), within two primitives
    assert 25 + BufferConfig().keep_on_text_change <= first <= 25 + BufferConfig().keep_on_text_change + 1 <= 25 + 16


def test_dead_generator_underruns_to_standing_without_jumps():
    loop, gen, board = _loop()
    qs = []
    loop.hooks.append(lambda info: qs.append(info["command"].q))

    def kill(t):
        if abs(t - 0.4) < 1e-9:
            gen.dead = True
        return False

    loop.run(duration_s=2.0, until=kill)
    q = np.array(qs)
    assert loop.buffer.underruns >= 1 and loop.worker.errors > 0
    from textop.robot import DEFAULT_DOF_POS

    assert np.allclose(q[-1], DEFAULT_DOF_POS)  # standing within the remaining 1.6 s
    assert np.abs(np.diff(q, axis=0)).max() < 0.1  # no jump


def test_realtime_run_measures_onset():
    loop, gen, board = _loop(realtime=True)

    def switch(t):
        if abs(t - 0.2) < 1e-9:
            board.submit("walk")
        return False

    stats = loop.run(duration_s=0.6, until=switch)
    assert stats.ticks == 30 and len(stats.onsets_s) == 1 and 0 < stats.onsets_s[0] < 0.25

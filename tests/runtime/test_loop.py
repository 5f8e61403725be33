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
    first = texts.index("wave left hand")
    # after the frames kept on a text change (those the controller reads), within one primitive (8 frames)
    assert loop.worker.keep == Follow.window and loop.buffer.underruns == 0
    assert first == 25 + Follow.window + 1 <= 25 + 8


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


def test_a_command_in_mid_primitive_replaces_it_without_a_jump():
    """The bundled generator in the runtime, commands typed every 1.0-1.3 s (mid-primitive): the largest joint step
    around a switch is no larger than where the stream itself switches texts at primitive boundaries."""
    import logging

    from textop.generator.model import MotionGenerator, bundled_model_path
    from textop.generator.schedule import generate_schedule
    from textop.generator.stream import StreamingGenerator
    from textop.runtime.app import RunOptions, Session

    logging.getLogger("textop").setLevel(logging.WARNING)
    texts = ["walk forward", "wave right hand", "turn left", "raise both hands", "stand", "walk backwards", "bow"]
    runtime, stream = [], []
    for seed in (0, 1):
        session = Session(RunOptions(realtime=False, headless=True, physics="off", seed=seed))
        session.schedule = [(t, 1.0 + 0.05 * i) for i, t in enumerate(texts)]
        q, seq = [], []
        session.loop.hooks.append(lambda info, q=q, seq=seq: (q.append(info["ref"].dof_pos[0]),
                                                              seq.append(info["ref"].seqs[0])))  # fmt: skip
        session.run()
        step = np.abs(np.diff(np.array(q), axis=0)).max(axis=1)
        runtime += [step[max(0, i - 2) : i + 12].max() for i in np.flatnonzero(np.diff(seq) != 0)]
        gen = StreamingGenerator(MotionGenerator.load(bundled_model_path()), seed=seed)
        motion, _ = generate_schedule(gen, [(t, 1.12) for t in texts])
        stream.append(np.abs(np.diff(motion.dof_pos, axis=0)).max())
    assert len(runtime) >= 2 * (len(texts) - 1) and max(runtime) <= max(stream) + 1e-9, (max(runtime), stream)

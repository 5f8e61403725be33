"""The reference re-anchored to the robot when a command starts: a robot that trailed its reference stops where it
is under a stationary command instead of walking the gap off."""

import numpy as np

from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT
from textop.robot.state import ReferenceWindow, RobotState
from textop.runtime.anchor import ReferenceAnchor


def _window(x: float, seq: int, vx: float = 0.0, k: int = 5) -> ReferenceWindow:
    pos = np.array([[x + vx * 0.02 * i, 0.5, DEFAULT_ROOT_HEIGHT] for i in range(k)])
    return ReferenceWindow(pos, np.tile([1.0, 0, 0, 0], (k, 1)), np.tile(DEFAULT_DOF_POS, (k, 1)),
                           np.zeros((k, 29)), seqs=[seq] * k)  # fmt: skip


def _state(xy, yaw=0.0, known=True) -> RobotState:
    quat = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
    return RobotState(0.0, DEFAULT_DOF_POS.copy(), np.zeros(29), quat, np.zeros(3),
                      root_pos=np.array([*xy, DEFAULT_ROOT_HEIGHT]) if known else None)  # fmt: skip


def test_a_new_command_starts_where_the_robot_is_and_keeps_the_windows_own_motion():
    anchor = ReferenceAnchor()
    first = anchor(_window(2.0, seq=1, vx=0.5), _state([0.8, 0.4], yaw=0.3))
    assert np.allclose(first.root_pos[0, :2], [0.8, 0.4])  # the reference's 1.2 m lead is gone
    assert np.allclose(np.diff(first.root_pos, axis=0), np.diff(_window(2.0, 1, vx=0.5).root_pos, axis=0))
    assert np.allclose(first.root_quat, [1.0, 0, 0, 0])  # its heading is its own (the robot's is not copied)
    later = anchor(_window(2.5, seq=1), _state([1.5, 0.4]))  # the same command: the same shift, whatever the robot
    assert np.allclose(later.root_pos[0, :2], [1.3, 0.4])
    again = anchor(_window(2.5, seq=2), _state([1.5, 0.4]))  # the next command re-anchors
    assert np.allclose(again.root_pos[0, :2], [1.5, 0.4])


def test_without_a_measured_position_the_reference_is_left_alone():
    ref = _window(2.0, seq=1)
    out = ReferenceAnchor()(ref, _state([0.0, 0.0], known=False))
    assert np.allclose(out.root_pos, ref.root_pos)


def test_a_stand_after_a_lagging_walk_does_not_walk_on():
    """A reference that walks backwards at 1 m/s (the walking prior manages ~0.3) for 3 s, then stands: with the
    anchor the simulated robot stops within 0.3 m; without it, it walks on toward the reference."""
    from textop.runtime.hybrid import HybridController
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.sim import build_model

    walk_s, stand_s = 3.0, 4.0

    def reference(i: int) -> ReferenceWindow:  # frames i..i+4 of the scripted reference, seq 1 then 2
        t = (i + np.arange(5)) * 0.02
        x = -np.minimum(t, walk_s)
        ref = _window(0.0, seq=1 if i * 0.02 < walk_s else 2)
        ref.root_pos[:, 0], ref.root_pos[:, 1] = x, 0.0
        return ref

    def stand_travel(reanchor: bool) -> float:
        sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
        sim.start()
        ctrl, anchor = HybridController(), ReferenceAnchor()
        seen = lambda i, s: anchor(reference(i), s) if reanchor else reference(i)  # noqa: E731
        ctrl.reset(sim.read_state(), seen(0, sim.read_state()))
        for i in range(int((walk_s + stand_s) * 50)):
            state = sim.read_state()
            if i == int(walk_s * 50):
                stop = state.root_pos[:2].copy()
            sim.send(ctrl.act(state, seen(i, state)))
            sim.advance(0.02)
        end = sim.read_state().root_pos
        assert end[2] > 0.6  # standing
        return float(np.linalg.norm(end[:2] - stop))

    anchored, free = stand_travel(reanchor=True), stand_travel(reanchor=False)
    assert anchored < 0.3 and free > 0.5, (anchored, free)

"""Two controllers on one robot: which reference frames need the whole-body policy, and a hand-over each way that
keeps the simulated G1 on its feet with no step in its joint targets."""

import numpy as np
import pytest

from textop.control import wbt as W
from textop.control.handover import HandoverConfig, HandoverController, mix, whole_body_frames
from textop.geometry import quat_from_euler
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES
from textop.robot.state import JointCommand, ReferenceWindow

WAIST_PITCH = JOINT_NAMES.index("waist_pitch_joint")


def _frame(z=DEFAULT_ROOT_HEIGHT, pitch=0.0, waist=0.0, hips=(0.0, 0.0)):
    dof = DEFAULT_DOF_POS.copy()
    dof[WAIST_PITCH] = waist
    dof[JOINT_NAMES.index("left_hip_pitch_joint")] += hips[0]
    dof[JOINT_NAMES.index("right_hip_pitch_joint")] += hips[1]
    quat = quat_from_euler(np.zeros(1), np.array([pitch]), np.zeros(1))[0]
    return np.array([0.0, 0.0, z]), quat, dof


def test_whole_body_frames_are_the_poses_a_walker_cannot_take():
    cfg = HandoverConfig(height_rise=0.08, hip_split=0.9)
    walker = [_frame(), _frame(z=0.72, pitch=0.1), _frame(hips=(-0.35, 0.35)), _frame(waist=0.1, pitch=0.1),
              _frame(z=0.78, waist=0.3, pitch=0.1)]  # the last: a walk starting off, leaning, the pelvis up
    whole = [_frame(z=0.55), _frame(z=0.7, waist=0.5, pitch=0.1), _frame(hips=(-1.2, 0.0)), _frame(z=0.9),
             _frame(z=0.72, waist=0.2, pitch=0.1)]
    for frames, want in ((walker, False), (whole, True)):
        pos, quat, dof = (np.array(x) for x in zip(*frames, strict=True))
        assert list(whole_body_frames(cfg, pos, quat, dof)) == [want] * 5


def test_mixing_commands_is_linear_and_counts_a_missing_feed_forward_as_zero():
    a = JointCommand(q=np.zeros(29), kp=np.ones(29), kd=np.ones(29), tau_ff=np.full(29, 2.0))
    b = JointCommand(q=np.ones(29), kp=np.full(29, 3.0), kd=np.ones(29))
    m = mix(a, b, 0.25)
    assert np.allclose(m.q, 0.25) and np.allclose(m.kp, 1.5) and np.allclose(m.tau_ff, 1.5)


@pytest.mark.skipif(not W.wbt_available(), reason="holosoma-inference (the wbt policy) not installed")
def test_a_hand_over_each_way_keeps_the_robot_up_and_its_targets_continuous():
    """Stand 2 s, a 25-deg bow held 2 s (the waist through the whole-body policy), stand 4 s: the walker hands over
    and takes back, the robot stays up and near where it stood, and no tick's targets jump more than the stand's own
    steps allow."""
    from textop.control.hybrid import HybridController
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.sim import build_model

    def reference(i: int) -> ReferenceWindow:
        t = (i + np.arange(5)) * 0.02
        bend = np.clip(np.minimum(t - 2.0, 5.0 - t), 0.0, 1.0)  # ramps up over 2-3 s, holds, down over 4-5 s
        dof = np.tile(DEFAULT_DOF_POS, (5, 1))
        dof[:, WAIST_PITCH] = 0.45 * bend
        pos = np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (5, 1))
        pos[:, 2] -= 0.05 * bend  # a bow lowers the pelvis a little
        quat = quat_from_euler(np.zeros(5), 0.0 * bend, np.zeros(5))
        return ReferenceWindow(pos, quat, dof, np.gradient(dof, 0.02, axis=0), index=i)

    sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
    sim.start()
    ctrl = HandoverController(HybridController(), W.WbtController(), HandoverConfig(lean=0.3))
    ctrl.reset(sim.read_state(), reference(0))
    last, steps = None, []
    for i in range(int(10.0 * 50)):
        state = sim.read_state()
        assert state.root_pos[2] > 0.6, f"fell at {i * 0.02:.2f} s"
        cmd = ctrl.act(state, reference(i))
        if last is not None:
            steps.append(np.abs(cmd.q - last).max())
        last = cmd.q
        sim.send(cmd)
        sim.advance(0.02)
    assert [who for _, who in ctrl.handovers] == ["whole_body", "walker"]
    end = sim.read_state()
    assert end.root_pos[2] > 0.7 and np.hypot(*end.root_pos[:2]) < 0.5, end.root_pos
    switch_ticks = [frame for frame, _ in ctrl.handovers]
    around = [steps[k - 1] for f in switch_ticks for k in range(f, f + 3) if 0 < k <= len(steps)]
    assert max(around) < 0.3, around  # blended: no jump to the other controller's pose in one tick


class _Stub:
    window = 5

    def __init__(self):
        self.resets = 0

    def reset(self, state, ref):
        self.resets += 1

    def act(self, state, ref):
        return JointCommand(q=np.zeros(29), kp=np.ones(29), kd=np.ones(29))


def test_an_upright_robot_is_not_handed_a_reference_stooped_far_past_it():
    """The generator's stands after a jump stoop 45-65 deg: the walker keeps such a reference unless the robot
    already leans within ``lean_gap`` of it."""
    from textop.robot.state import RobotState

    pos, quat, dof = _frame(z=0.7, pitch=0.5, waist=0.4)  # leans 0.9 rad, the pelvis lowered
    ref = ReferenceWindow(np.tile(pos, (5, 1)), np.tile(quat, (5, 1)), np.tile(dof, (5, 1)), np.zeros((5, 29)))
    for robot_lean, handed in ((0.0, False), (0.6, True)):
        robot_dof = DEFAULT_DOF_POS.copy()
        robot_dof[WAIST_PITCH] = robot_lean
        state = RobotState(0.0, robot_dof, np.zeros(29), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
        ctrl = HandoverController(_Stub(), _Stub())
        ctrl.reset(state, ref)
        ctrl.act(state, ref)
        assert (ctrl.active is ctrl.whole_body) == handed, robot_lean


def test_a_reference_that_sets_off_travelling_goes_back_to_the_walker_at_once():
    """A run typed after a bow sets off still leaning: the whole-body policy hands back on the first travelling tick
    (not after ``hold_s``), the robot being upright."""
    from textop.robot.state import RobotState

    pos, quat, dof = _frame(z=0.6)  # a squat...
    still = ReferenceWindow(np.tile(pos, (5, 1)), np.tile(quat, (5, 1)), np.tile(dof, (5, 1)), np.zeros((5, 29)))
    moving = ReferenceWindow(still.root_pos + np.arange(5)[:, None] * [0.01, 0.0, 0.0], still.root_quat,
                             still.dof_pos, still.dof_vel)  # ...setting off at 0.5 m/s  # fmt: skip
    state = RobotState(0.0, DEFAULT_DOF_POS.copy(), np.zeros(29), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    ctrl = HandoverController(_Stub(), _Stub())
    ctrl.reset(state, still)
    ctrl.act(state, still)
    assert ctrl.active is ctrl.whole_body
    ctrl.act(state, moving)
    assert ctrl.active is ctrl.walker

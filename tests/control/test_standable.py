"""The standable projection of a whole-body reference: feet flat on the floor, the CoM over them, the pelvis no lower
than the robot gets, the robot's own CoM error fed back; and a squat it makes holdable on the simulated G1."""

import mujoco
import numpy as np
import pytest

from textop.control import wbt as W
from textop.control.standable import FEET, StandableConfig, StandableController, StandablePose
from textop.geometry import quat_from_euler, quat_mul, quat_yaw, rotate_z
from textop.robot import BODY_NAMES, DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES
from textop.robot.state import ReferenceWindow

J = JOINT_NAMES.index


# The bottom frame of a generated "squat low" (bundled model, seed 0, session 24): a wide horse stance, the pelvis at
# 0.335 m, the waist 0.5 rad forward, the arms forward, the knees 0.23 rad apart (one foot leaves the floor).
SQUAT_BOTTOM = np.array([-1.62, 0.35, -0.04, 2.42, -0.7, -0.13, -1.77, -0.4, 0.1, 2.65, -0.65, 0.14, -0.05, -0.04, 0.52,
                         -0.8, 0.49, -0.21, 0.39, 0.32, 0.09, 0.32, -0.3, -0.46, 0.1, 0.38, -0.25, 0.11, -0.5])
SQUAT_BOTTOM_QUAT = np.array([0.995, 0.063, -0.076, 0.005])


def _squat(s: float, pitch: float = 0.0, yaw: float = 0.0):
    """The pose ``s`` of the way from standing to ``SQUAT_BOTTOM`` (not standable as given), pitched and turned."""
    dof = DEFAULT_DOF_POS + (SQUAT_BOTTOM - DEFAULT_DOF_POS) * s
    tilt = quat_from_euler(np.zeros(1), np.array([pitch]), np.array([yaw]))[0]
    base = np.array([1.0, 0.0, 0.0, 0.0]) + (SQUAT_BOTTOM_QUAT - [1.0, 0.0, 0.0, 0.0]) * s
    quat = quat_mul(tilt, base / np.linalg.norm(base))
    return np.array([0.3, -0.2, 0.78 - 0.445 * s]), quat, dof


def _solved(pose: StandablePose, ticks: int = 8, **kw):
    ref = _squat(1.0, pitch=0.35, yaw=0.4)
    for _ in range(ticks):
        _, quat, dof = pose.project(*ref, **kw)
    d = mujoco.MjData(pose.model)
    d.qpos[:] = pose.configuration.q
    mujoco.mj_kinematics(pose.model, d)
    mujoco.mj_comPos(pose.model, d)
    return ref, quat, dof, d


def test_the_projection_puts_both_feet_flat_on_the_floor_and_the_com_over_them():
    pose = StandablePose()
    cfg = pose.config
    ref, quat, dof, d = _solved(pose)
    feet = [pose.model.body(b).id for b in FEET]
    assert np.allclose(d.xpos[feet, 2], cfg.foot_height, atol=0.005), d.xpos[feet, 2]
    for b in feet:  # soles flat: each foot's z axis is the world's
        assert d.xmat[b].reshape(3, 3)[2, 2] > np.cos(np.radians(3))
    height = d.qpos[2]
    assert height >= cfg.min_pelvis_height - 0.01, height  # the reference asked for 0.16 m
    yaw = quat_yaw(ref[1][None])
    ahead = rotate_z(-yaw, (d.subtree_com[1] - d.xpos[feet].mean(axis=0))[None])[0]
    want = cfg.com_forward + cfg.com_per_drop * (DEFAULT_ROOT_HEIGHT - height)
    assert abs(ahead[0] - want) < 0.01 and abs(ahead[1]) < 0.01, ahead
    torso, want_torso = W.torso_quat(quat[None], dof[None]), W.torso_quat(ref[1][None], ref[2][None])
    assert abs(abs(float(torso[0] @ want_torso[0])) - 1.0) < 1e-3  # the torso's orientation (the bow's lean) kept
    assert np.abs(dof - ref[2]).max() > 0.05  # it did have to move the joints


def test_the_projected_pelvis_is_the_one_that_goes_with_the_feet_left_where_the_reference_has_them():
    """The pelvis position returned is the solved one: with it, the projected pose puts the feet where the
    reference's own feet are (a policy reading its planar drift is not asked to step), and for this squat that is
    centimetres from the reference's pelvis."""
    from textop.robot.kinematics import fk_mujoco

    pose = StandablePose()
    ref = _squat(1.0, pitch=0.35, yaw=0.4)
    for _ in range(8):
        pos, quat, dof = pose.project(*ref)
    feet = [BODY_NAMES.index(b) for b in FEET]
    given, _ = fk_mujoco(ref[0][None], ref[1][None], ref[2][None])
    solved, _ = fk_mujoco(pos[None], quat[None], dof[None])
    np.testing.assert_allclose(solved[0, feet, :2], given[0, feet, :2], atol=0.01)
    np.testing.assert_allclose(solved[0, feet, 2], pose.config.foot_height, atol=0.005)
    assert np.linalg.norm(pos[:2] - ref[0][:2]) > 0.02, pos - ref[0]


def test_a_robot_com_ahead_of_its_feet_moves_the_target_back_by_at_most_the_cap():
    cfg = StandableConfig()
    ahead = []
    for robot_com in (None, np.array([cfg.com_forward + 0.03, 0.0, 0.0]), np.array([0.5, 0.0, 0.0])):
        pose = StandablePose(cfg)
        _, _, _, d = _solved(pose, robot_com=robot_com)
        feet = [pose.model.body(b).id for b in FEET]
        ahead.append(rotate_z(-np.array([0.4]), (d.subtree_com[1] - d.xpos[feet].mean(axis=0))[None])[0, 0])
    assert ahead[0] - ahead[1] == pytest.approx(0.03 * cfg.com_feedback, abs=0.005)
    assert ahead[0] - ahead[2] == pytest.approx(cfg.com_feedback_cap, abs=0.005)


def test_the_com_offset_of_a_standing_robot_is_just_ahead_of_its_ankles():
    pose = StandablePose()
    offset = pose.com_offset(np.array([1.0, 0.0, 0.0, 0.0]), DEFAULT_DOF_POS)
    assert 0.0 < offset[0] < 0.06 and abs(offset[1]) < 0.01, offset


def _hold_squat(controller, seconds: float = 6.0) -> tuple[float, float, bool]:
    """(lowest pelvis, planar travel, fell) of the simulated G1 given ``_squat``, sinking over 2.5 s, then held."""
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.sim import build_model

    def reference(i: int) -> ReferenceWindow:
        pos, quat, dof = _squat(min(1.0, i * 0.02 / 2.5))
        pos[:2] = 0.0
        return ReferenceWindow(pos[None], quat[None], dof[None], np.zeros((1, 29)), index=i)

    sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
    sim.start()
    controller.reset(sim.read_state(), reference(0))
    lowest, fell = DEFAULT_ROOT_HEIGHT, False
    for i in range(int(seconds * 50)):
        state = sim.read_state()
        lowest = min(lowest, state.root_pos[2])
        if state.root_pos[2] < 0.3:
            fell = True
            break
        sim.send(controller.act(state, reference(i)))
        sim.advance(0.02)
    return lowest, float(np.hypot(*sim.read_state().root_pos[:2])), fell


@pytest.mark.skipif(not W.wbt_available(), reason="holosoma-inference (the wbt policy) not installed")
def test_the_whole_body_policy_holds_the_projected_squat_where_it_stands():
    lowest, travel, fell = _hold_squat(StandableController(W.WbtController()))
    assert not fell and DEFAULT_ROOT_HEIGHT - lowest > 0.15 and travel < 0.3, (lowest, travel, fell)
    lowest, travel, fell = _hold_squat(W.WbtController())  # the same reference as given: it steps off or falls
    assert fell or travel > 0.3, (lowest, travel, fell)


def test_data_standable_writes_each_motion_projected_frame_by_frame(tmp_path):
    """`textop data standable`: a squat that lifts a foot becomes one on flat feet, at least min_pelvis_height up,
    labels kept; the frames are solved in order (warm-started), so the last one is settled."""
    from textop.cli.main import main
    from textop.motion.motion import Motion, load_motion, save_motion
    from textop.robot.kinematics import fk_mujoco

    frames = [_squat(s, pitch=0.3) for s in np.linspace(0.0, 1.0, 40)]
    motion = Motion(fps=50.0, root_pos=np.array([f[0] for f in frames]), root_quat=np.array([f[1] for f in frames]),
                    dof_pos=np.array([f[2] for f in frames]), labels=[(0, 40, "squat")])  # fmt: skip
    save_motion(motion, tmp_path / "squat.npz")
    assert main(["data", "standable", str(tmp_path / "squat.npz"), "--out", str(tmp_path / "out")]) == 0
    out = load_motion(tmp_path / "out" / "squat.npz")
    assert out.num_frames == 40 and [tuple(lb) for lb in out.labels] == [(0, 40, "squat")]
    cfg = StandableConfig()
    assert out.root_pos[:, 2].min() >= cfg.min_pelvis_height - 1e-9
    pos, _ = fk_mujoco(out.root_pos, out.root_quat, out.dof_pos)
    feet = [BODY_NAMES.index(b) for b in FEET]
    assert np.abs(pos[-1, feet, 2] - cfg.foot_height).max() < 0.01  # flat on the floor at the bottom of the squat
    before, _ = fk_mujoco(motion.root_pos[-1:], motion.root_quat[-1:], motion.dof_pos[-1:])
    assert np.abs(before[0, feet, 2] - cfg.foot_height).max() > 0.02  # as given, one foot was 2.8 cm off

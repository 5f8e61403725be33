import numpy as np
import pytest
import torch
from helpers import synthetic_motion

from textop.geometry import quat_angle, quat_mul, quat_to_euler, rotate_z, yaw_quat
from textop.motion import InitPose, Motion, motion_to_features
from textop.motion.representations import REPRESENTATIONS, get_representation
from textop.robot import JOINT_NAMES, fk_mujoco

NAMES = list(REPRESENTATIONS)
# joints that move no body origin of the G1 (leaves, or a body origin on the joint axis): position-only
# beyondmimic cannot recover them; wrist roll is only seen through wrist pitch (ill-conditioned near 0)
HIDDEN = [i for i, n in enumerate(JOINT_NAMES) if "ankle_roll" in n or "wrist_yaw" in n or "wrist_roll" in n]
SEEN = [i for i in range(len(JOINT_NAMES)) if i not in HIDDEN]
EXACT = 1e-9  # ours, humanml3d, robotmdm: float64 round-off
BODY_TOL = 1e-4  # beyondmimic: IK stops within 1e-5 m per link (measured <= 1e-5)
SEEN_DOF_TOL = 1e-3  # beyondmimic, rad, joints that move a body origin (measured <= 2e-4)


def _start(m, i=0):
    return InitPose(m.root_pos[i], m.root_quat[i])


def _moved(m: Motion, yaw: float, shift) -> Motion:
    pos = rotate_z(np.asarray(yaw), m.root_pos) + np.asarray(shift)
    quat = quat_mul(np.broadcast_to(yaw_quat(np.asarray(yaw)), m.root_quat.shape), m.root_quat)
    return Motion(m.fps, pos, quat, m.dof_pos, m.contacts, source=m.source)


def test_registry_dims_follow_the_paper_table():
    assert {n: r.dim for n, r in REPRESENTATIONS.items()} == {"ours": 69, "beyondmimic": 187, "humanml3d": 213,
                                                              "robotmdm": 66}  # fmt: skip
    assert get_representation("ours") is REPRESENTATIONS["ours"]
    with pytest.raises(ValueError, match="choose from"):
        get_representation("smpl")
    for r in REPRESENTATIONS.values():
        covered = np.zeros(r.dim, int)
        for s in r.slices.values():
            covered[s] += 1
        assert (covered == 1).all(), r.name  # the named slices tile the feature exactly
    assert REPRESENTATIONS["robotmdm"].contact_slice is None and REPRESENTATIONS["beyondmimic"].dof_slice is None


def test_ours_delegates_to_the_69d_feature():
    m = synthetic_motion(60)
    np.testing.assert_array_equal(REPRESENTATIONS["ours"].encode(m), motion_to_features(m)[0])


@pytest.mark.parametrize("name", NAMES)
def test_round_trip(name):
    rep = REPRESENTATIONS[name]
    m = synthetic_motion(150, seed=1, turn=2.5)
    f = rep.encode(m)
    assert f.shape == (m.num_frames - 1, rep.dim) and np.isfinite(f).all()
    back = rep.decode(f, _start(m))
    n = len(f)
    assert back.num_frames == n
    np.testing.assert_allclose(back.root_pos, m.root_pos[:n], atol=EXACT)
    assert quat_angle(back.root_quat, m.root_quat[:n]).max() < 1e-7
    if name == "beyondmimic":
        body = fk_mujoco(back.root_pos, back.root_quat, back.dof_pos)[0]
        np.testing.assert_allclose(body, fk_mujoco(m.root_pos[:n], m.root_quat[:n], m.dof_pos[:n])[0], atol=BODY_TOL)
        np.testing.assert_allclose(back.dof_pos[:, SEEN], m.dof_pos[:n, SEEN], atol=SEEN_DOF_TOL)
    else:
        np.testing.assert_allclose(back.dof_pos, m.dof_pos[:n], atol=EXACT)
    if rep.contact_slice is not None:
        np.testing.assert_array_equal(back.contacts, m.contacts[:n])


@pytest.mark.parametrize("name", NAMES)
def test_invariant_to_yaw_and_translation_and_decodes_from_any_start(name):
    rep = REPRESENTATIONS[name]
    m = synthetic_motion(40, seed=2)
    moved = _moved(m, 1.3, [2.0, -1.0, 0.0])
    f = rep.encode(m)
    np.testing.assert_allclose(rep.encode(moved), f, atol=1e-9)
    back = rep.decode(f, _start(moved))  # the same features continue from the moved start
    np.testing.assert_allclose(back.root_pos, moved.root_pos[:-1], atol=1e-9)
    assert quat_angle(back.root_quat, moved.root_quat[:-1]).max() < 1e-7


@pytest.mark.parametrize("name", NAMES)
def test_next_pose_is_the_frame_after(name):
    rep = REPRESENTATIONS[name]
    m = synthetic_motion(30, seed=3, turn=2.0)
    f = rep.encode(m)[:12]
    yaw0 = float(quat_to_euler(m.root_quat[0])[2])
    d = rep.decode_arrays(f, m.root_pos[0], np.asarray(yaw0))
    pos, yaw = rep.next_pose(f, d, yaw0)
    np.testing.assert_allclose(pos[:2], m.root_pos[12, :2], atol=1e-6)
    assert np.cos(yaw - quat_to_euler(m.root_quat[12])[2]) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_rebase_gives_the_features_of_the_window_itself(name):
    rep = REPRESENTATIONS[name]
    m = synthetic_motion(60, seed=4, turn=2.0)
    f = rep.encode(m)
    direct = rep.encode(m.slice(20, 31))  # 10 features of frames 20..29
    np.testing.assert_allclose(rep.rebase(f[20:30]), direct, atol=1e-9)
    assert rep.window_relative == (name == "beyondmimic")
    batch = torch.as_tensor(np.stack([f[20:30], f[5:15]]))
    np.testing.assert_allclose(rep.rebase(batch)[0].numpy(), direct, atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_torch_decode_matches_numpy(name):
    rep = REPRESENTATIONS[name]
    m = synthetic_motion(40, seed=5)
    f = rep.encode(m)
    ft = torch.as_tensor(np.stack([f[:10], f[10:20]]))
    d = rep.decode_arrays(ft, torch.zeros(2, 3, dtype=ft.dtype), torch.zeros(2, dtype=ft.dtype))
    for i, sl in enumerate((slice(0, 10), slice(10, 20))):
        n = rep.decode_arrays(f[sl], np.zeros(3), np.asarray(0.0))
        np.testing.assert_allclose(d.root_pos[i].numpy(), n.root_pos, atol=1e-9)
        np.testing.assert_allclose(d.root_quat[i].numpy(), n.root_quat, atol=1e-9)
        if d.dof_pos is None:  # beyondmimic in torch: body positions only (no IK)
            np.testing.assert_allclose(d.body_pos[i].numpy(), n.body_pos, atol=1e-9)
        else:
            np.testing.assert_allclose(d.dof_pos[i].numpy(), n.dof_pos, atol=1e-9)


def test_beyondmimic_hidden_joints_come_back_as_the_guess():
    rep = REPRESENTATIONS["beyondmimic"]
    m = synthetic_motion(20, seed=6)
    guess = m.dof_pos[0].copy()
    guess[HIDDEN] = 0.123
    back = rep.decode(rep.encode(m), _start(m), dof_guess=guess)
    ankle_roll = [i for i, n in enumerate(JOINT_NAMES) if "ankle_roll" in n or "wrist_yaw" in n]
    np.testing.assert_allclose(back.dof_pos[:, ankle_roll], 0.123, atol=1e-6)


def test_quaternion_features_stay_in_one_hemisphere():
    m = synthetic_motion(200, seed=7, turn=3.0)  # yaw sweeps several turns
    for name in ("humanml3d", "robotmdm"):
        rep = REPRESENTATIONS[name]
        q = rep.encode(m)[:, rep.slices["root_quat"]]
        assert (q[:, 0] > 0.9).all()  # yaw removed: only the small roll/pitch remain
    bm = REPRESENTATIONS["beyondmimic"]
    q = bm.rebase(bm.encode(m)[100:110])[:, bm.slices["root_quat"]]
    assert (q[:, 0] > 0.9).all()


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_long_walk(name, walking_clip):
    rep = REPRESENTATIONS[name]
    m = walking_clip.slice(1000, 1200)
    back = rep.decode(rep.encode(m), _start(m))
    n = back.num_frames
    np.testing.assert_allclose(back.root_pos, m.root_pos[:n], atol=EXACT)
    if name == "beyondmimic":
        body = fk_mujoco(back.root_pos, back.root_quat, back.dof_pos)[0]
        np.testing.assert_allclose(body, fk_mujoco(m.root_pos[:n], m.root_quat[:n], m.dof_pos[:n])[0], atol=BODY_TOL)
    else:
        np.testing.assert_allclose(back.dof_pos, m.dof_pos[:n], atol=EXACT)


def test_synthetic_motion_is_not_degenerate():
    """The round trips above mean something: the test motion turns, tilts and moves every joint."""
    m = synthetic_motion(150, seed=1, turn=2.5)
    roll, pitch, _ = quat_to_euler(m.root_quat)
    assert np.ptp(roll) > 0.05 and np.ptp(pitch) > 0.1 and (np.ptp(m.dof_pos, axis=0) > 0.05).all()

import numpy as np
import pytest

from textop.retarget.pipeline import RetargetConfig, retarget_file, retarget_human
from textop.retarget.skeleton import HumanMotion, SkeletonError
from textop.robot.g1 import body_index
from textop.robot.kinematics import fk_mujoco

BANDAI = "human_bvh_bandai_namco/dataset-2"


def _wrist_heights(motion):
    pos, _ = fk_mujoco(motion.root_pos, motion.root_quat, motion.dof_pos)
    left, right = body_index(["left_wrist_yaw_link", "right_wrist_yaw_link"])
    return pos[:, left, 2], pos[:, right, 2]


def test_a_raised_hand_raises_that_wrist(tmp_path):
    """A constructed Bandai-named BVH (tests/human_helpers.py): the file path end to end (reader, skeleton
    detection, IK) puts the raised hand's wrist above the G1's shoulders and the other one down."""
    from human_helpers import bandai_bvh

    (r,) = retarget_file(bandai_bvh(tmp_path / "wave_left.bvh.gz", raise_arm="left"))
    left, right = _wrist_heights(r.motion)
    assert left.max() > 1.1  # above the shoulders (G1 shoulder ~1.08 m standing)
    assert left.max() > right.max() + 0.3 and r.quality.limit_violations == 0
    (r2,) = retarget_file(bandai_bvh(tmp_path / "wave_right.bvh", raise_arm="right"))
    left2, right2 = _wrist_heights(r2.motion)
    assert right2.max() > left2.max() + 0.3
    (w,) = retarget_file(bandai_bvh(tmp_path / "walk.bvh", frames=200, walk=0.6))  # the root carried along
    assert np.linalg.norm(w.motion.root_pos[0, :2]) < 0.1 and w.motion.root_pos[-1, 0] > 1.0
    assert 0.6 < np.median(w.motion.root_pos[:, 2]) < 0.85


def test_walk_quality_and_format(shared_data):
    (r,) = retarget_file(shared_data / BANDAI / "dataset-2_walk_normal_002.bvh.gz")
    m, q = r.motion, r.quality
    assert m.fps == 50.0 and m.contacts.shape == (m.num_frames, 2)
    assert q.foot_skating_cm_s < 2.0 and q.penetration_cm < 1.0 and q.limit_violations == 0
    assert q.ee_error_cm < 5.0
    assert q.swing_clearance_cm > 1.5  # the swing foot lifts (it used to slide along the floor at ~0 cm)
    # starts facing +x at the origin, and walks forward
    assert np.linalg.norm(m.root_pos[0, :2]) < 0.1
    assert m.root_pos[-1, 0] > 1.0
    assert 0.6 < np.median(m.root_pos[:, 2]) < 0.85
    assert m.contacts.mean() > 0.3


def test_cmu_clip(shared_data):
    (r,) = retarget_file(shared_data / "human_cmu_asfamc/03/03_01.amc.gz")
    assert r.quality.limit_violations == 0 and r.quality.penetration_cm < 1.0
    assert r.motion.num_frames == pytest.approx(432 / 120 * 50, abs=2)


def test_unknown_skeleton_is_a_clear_error():
    pos = np.random.default_rng(0).normal(size=(10, 3, 3))
    h = HumanMotion(fps=30, joint_names=["a", "b", "c"], parents=[-1, 0, 1], positions=pos, source="x.bvh")
    with pytest.raises(SkeletonError, match="--skeleton"):
        retarget_human(h, RetargetConfig())
    with pytest.raises(SkeletonError, match="not in skeleton"):
        retarget_human(h, RetargetConfig(skeleton="bandai"))


def test_fast_run_keeps_the_body_on_its_targets(shared_data):
    # A steep toe-off pitch used to pull the pelvis 25 cm down (foot orientation held firmly in the air).
    f = shared_data / "human_bvh_bandai_namco/dataset-1/dataset-1_run_chimpira_001.bvh.gz"
    (r,) = retarget_file(f)
    assert r.quality.ee_error_cm < 2.0 and r.quality.max_ee_error_cm < 10.0
    pelvis = r.targets.points["pelvis"][:, 2] + r.targets.height_shift
    assert np.abs(r.motion.root_pos[:, 2] - pelvis).max() < 0.08


def test_swing_foot_keeps_the_clearance_flattening_before_lifting():
    from textop.retarget.targets import g1_sole_height, swing_feet

    t = 40
    ankle = np.tile([0.0, 0.0, 0.12], (t, 1))
    pitch = np.full(t, 0.6)  # a human toe-off: toe 34 deg down buries a rigid G1 toe
    yaw = np.zeros(t)
    assert (g1_sole_height(ankle, swing_feet(ankle, pitch, yaw, np.zeros(t))[0]) < 0.03).all()
    need = np.full(t, 0.05)
    rot, lifted = swing_feet(ankle, pitch, yaw, need)
    assert (g1_sole_height(lifted, rot) >= 0.05 - 1e-3).all()
    assert np.allclose(lifted, ankle)  # flattening the pitch was enough: the ankle stays where the human's is
    assert 0.0 < -rot[0, 2, 0] < np.sin(0.6)  # still some toe-down, less than the human's
    high = np.full(t, 0.15)  # more than a flat foot at this ankle height gives: the ankle rises
    rot, lifted = swing_feet(ankle, pitch, yaw, high)
    assert np.allclose(rot[:, 2, 0], 0.0, atol=1e-6) and (g1_sole_height(lifted, rot) >= 0.15 - 1e-3).all()

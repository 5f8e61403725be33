import numpy as np

from textop.motion.contacts import contacts_from_ankles


def test_contact_rule_thresholds():
    ankles = np.zeros((6, 2, 3))
    ankles[:, 0, 2] = [0.05, 0.05, 0.25, 0.25, 0.05, 0.05]  # left: jumps up (fast), stays high, comes down
    ankles[:, 1, 0] = [0, 0.01, 0.02, 0.12, 0.13, 0.14]  # right: a fast step (0.1 m) between frames 2 and 3
    c = contacts_from_ankles(ankles)
    assert c[:, 0].tolist() == [1, 0, 0, 0, 1, 1]  # 0 while moving fast (frames 1, 3) or above 0.2 m (2)
    assert c[:, 1].tolist() == [1, 1, 0, 1, 1, 1]


def test_walking_clip_alternates(lafan_walk):
    c = lafan_walk.contacts
    lifts = [int(np.sum(np.diff(c[:, k]) == -1)) for k in (0, 1)]
    assert min(lifts) > 50  # each foot leaves the ground again and again over the 4-minute clip
    # While one foot swings the other one stands: contacts alternate, they don't drop together.
    assert c[c[:, 0] == 0, 1].mean() > 0.9 and c[c[:, 1] == 0, 0].mean() > 0.9


def test_true_contacts_separate_stance_from_swing_on_a_real_walk(lafan_walk):
    """The paper's channel marks nearly every frame of a walk; true contact (slow and low) about 60-80 %, and
    mostly one foot at a time while walking."""
    from textop.motion.contacts import compute_contacts, true_contacts

    m = lafan_walk.slice(0, 3000)
    feet = true_contacts(m.root_pos, m.root_quat, m.dof_pos, m.fps)
    paper = compute_contacts(m.root_pos, m.root_quat, m.dof_pos)
    assert paper.mean() > 0.85
    assert 0.5 < feet.mean() < 0.85
    assert (feet[:, 0] != feet[:, 1]).mean() > 0.2  # alternating stance


def test_a_lifted_or_sliding_foot_is_not_in_contact():
    from textop.motion.contacts import true_contacts
    from textop.motion.motion import Motion
    from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT

    n = 100
    still = Motion(fps=50.0, root_pos=np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (n, 1)),
                   root_quat=np.tile([1.0, 0, 0, 0], (n, 1)), dof_pos=np.tile(DEFAULT_DOF_POS, (n, 1)))  # fmt: skip
    assert true_contacts(still.root_pos, still.root_quat, still.dof_pos).all()
    lifted = still.root_pos + [0.0, 0.0, 0.09]  # both ankles 9 cm higher
    assert not true_contacts(lifted, still.root_quat, still.dof_pos).any()
    sliding = still.root_pos + np.outer(np.arange(n) / 50.0, [1.0, 0.0, 0.0])  # 1 m/s at floor height
    assert not true_contacts(sliding, still.root_quat, still.dof_pos).any()


def _standing(n: int):
    from textop.motion.contacts import sole_heights
    from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT
    from textop.robot.g1 import FEET_BODIES, body_index
    from textop.robot.kinematics import fk_mujoco

    root = np.tile([0.0, 0.0, DEFAULT_ROOT_HEIGHT], (n, 1))
    quat, dof = np.tile([1.0, 0, 0, 0], (n, 1)), np.tile(DEFAULT_DOF_POS, (n, 1))
    pos, q = fk_mujoco(root[:1], quat[:1], dof[:1])
    feet = body_index(FEET_BODIES)
    root[:, 2] -= sole_heights(pos[:, feet], q[:, feet]).min()  # soles exactly on the floor
    return root, quat, dof


def test_foot_metrics_flag_a_sliding_foot_and_pass_a_lifted_swing():
    from textop.motion.contacts import foot_metrics

    n = 100
    root, quat, dof = _standing(n)
    glide = np.outer(np.arange(n) / 50.0, [1.0, 0.0, 0.0])  # 1 m/s forward
    sliding = foot_metrics(root + glide, quat, dof)
    assert abs(sliding.swing_clearance_cm) < 0.05 and sliding.swing_share_pct == 100.0
    assert sliding.skating_cm_s > 90  # a foot on the floor moving at 1 m/s
    lifted = foot_metrics(root + glide + [0.0, 0.0, 0.03], quat, dof)
    assert abs(lifted.swing_clearance_cm - 3.0) < 0.05 and abs(lifted.swing_clearance_p10_cm - 3.0) < 0.05
    assert lifted.floating_pct == 100.0 and lifted.skating_cm_s == 0.0
    still = foot_metrics(root, quat, dof)
    assert np.isnan(still.swing_clearance_cm) and still.swing_share_pct == 0.0  # no swing, no clearance figure
    assert still.skating_cm_s < 1e-6 and still.floating_pct == 0.0 and still.penetration_cm < 1e-6
    sunk = foot_metrics(root - [0.0, 0.0, 0.02], quat, dof)
    assert abs(sunk.penetration_cm - 2.0) < 1e-3


def test_foot_metrics_need_two_frames():
    import pytest

    from textop.motion.contacts import foot_metrics

    root, quat, dof = _standing(1)
    with pytest.raises(ValueError, match="at least 2 frames"):
        foot_metrics(root, quat, dof)

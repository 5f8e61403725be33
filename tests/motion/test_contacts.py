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

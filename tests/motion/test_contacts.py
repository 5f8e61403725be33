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

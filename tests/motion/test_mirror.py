import numpy as np
import pytest
from helpers import synthetic_motion

from textop.motion import mirror_motion, mirror_text
from textop.robot import BODY_MIRROR_PERM, fk_mujoco


def test_mirror_twice_is_identity():
    m = synthetic_motion(80, labels=[(0, 40, "wave left hand"), (40, 80, "turn right")])
    mm = mirror_motion(mirror_motion(m))
    for key in ("root_pos", "root_quat", "dof_pos", "contacts"):
        assert np.allclose(getattr(mm, key), getattr(m, key))
    assert mm.labels == m.labels
    assert mirror_motion(m).labels == [(0, 40, "wave right hand"), (40, 80, "turn left")]


def _assert_fk_reflected(m, tol=0.01):
    pos, _ = fk_mujoco(m.root_pos, m.root_quat, m.dof_pos)
    mm = mirror_motion(m)
    mpos, _ = fk_mujoco(mm.root_pos, mm.root_quat, mm.dof_pos)
    reflected = pos[:, BODY_MIRROR_PERM] * np.array([1, -1, 1])
    assert np.abs(mpos - reflected).max() < tol


def test_fk_of_mirror_is_reflected_fk():
    _assert_fk_reflected(synthetic_motion(100))


def test_fk_of_mirror_is_reflected_fk_walk(walking_clip):
    _assert_fk_reflected(walking_clip.slice(0, 1000))


def test_contacts_swap():
    m = synthetic_motion(30)
    assert np.array_equal(mirror_motion(m).contacts, m.contacts[:, ::-1])


@pytest.mark.parametrize(
    "text,expected",
    [
        ("wave left hand", "wave right hand"),
        ("Turn LEFT then right", "Turn RIGHT then left"),
        ("step leftward", "step rightward"),
        ("Left-handed counterclockwise spin", "Right-handed clockwise spin"),
        ("bright upright stance", "bright upright stance"),  # 'right' inside a word is not a side
        ("walk forward", "walk forward"),
    ],
)
def test_mirror_text(text, expected):
    assert mirror_text(text) == expected
    assert mirror_text(mirror_text(text)) == text


def test_mirror_features_are_the_features_of_the_mirror(walking_clip):
    from textop.motion.features import mirror_features, motion_to_features

    m = walking_clip.slice(1000, 1400)
    f = motion_to_features(m)[0]
    np.testing.assert_allclose(mirror_features(f), motion_to_features(mirror_motion(m))[0], atol=1e-9)
    np.testing.assert_array_equal(mirror_features(mirror_features(f)), f)


@pytest.mark.parametrize(
    "text,canonical,flipped",
    [("wave left hand", "wave right hand", True), ("wave right hand", "wave right hand", False),
     ("walk sideways to the left", "walk sideways to the right", True), ("turn left, then right", None, False),
     ("rotate counterclockwise", "rotate clockwise", True), ("stand upright", None, False)],
)  # fmt: skip
def test_canonical_side(text, canonical, flipped):
    from textop.motion.mirror import canonical_side

    assert canonical_side(text) == (canonical or text, flipped)


def test_every_phrasing_of_a_side_is_mirrored_to_its_canonical_right():
    from textop.motion.mirror import canonical_side
    from textop.text.paraphrase import paraphrases

    for text in ("lift your left arm", "please raise the LEFT hand", "wave with your left hand", "turn to the left",
                 *[p for p in paraphrases("raise up left hand") if "left" in p.lower()][:40]):  # fmt: skip
        canon, flipped = canonical_side(text)
        assert flipped and "right" in canon.lower() and "left" not in canon.lower(), text
    assert canonical_side("wave both hands") == ("wave both hands", False)
    assert canonical_side("turn left and then right")[1] is False  # both sides named: no mirror

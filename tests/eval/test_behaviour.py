"""The vocabulary benchmark's kinematic judges on constructed motions (no generator involved)."""

import numpy as np
import pytest

from textop.eval.behaviour import JUDGES, judge, read_vocabulary
from textop.geometry import quat_from_euler
from textop.motion.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, JOINT_NAMES


def _motion(vx=0.0, vy=0.0, yaw_rate=0.0, seconds=4.0, dof=None, z=None, yaw0=0.3) -> Motion:
    n = int(seconds * 50) + 1
    t = np.arange(n) / 50.0
    yaw = yaw0 + yaw_rate * t
    c, s = np.cos(yaw0), np.sin(yaw0)  # velocities in the starting heading frame
    pos = np.stack([(c * vx - s * vy) * t, (s * vx + c * vy) * t, np.full(n, DEFAULT_ROOT_HEIGHT)], -1)
    if z is not None:
        pos[:, 2] = z(t)
    quat = quat_from_euler(np.zeros(n), np.zeros(n), yaw)
    q = np.tile(DEFAULT_DOF_POS if dof is None else dof, (n, 1))
    return Motion(fps=50.0, root_pos=pos, root_quat=quat, dof_pos=q, source="constructed")


def _arm_up(side: str) -> np.ndarray:
    q = DEFAULT_DOF_POS.copy()
    q[JOINT_NAMES.index(f"{side}_shoulder_pitch_joint")] = -2.8  # arm straight up
    q[JOINT_NAMES.index(f"{side}_elbow_joint")] = 0.0
    return q


def test_walking_backwards_fails_forward_and_passes_backward():
    back = _motion(vx=-0.4)
    assert judge("backward", back) and not judge("forward", back)
    fwd = _motion(vx=0.5)
    assert judge("forward", fwd) and not judge("backward", fwd) and not judge("still", fwd)
    assert not judge("forward", _motion(vx=2.0))  # a run is not a walk...
    assert judge("fast", _motion(vx=2.0))  # ...it is fast
    assert not judge("forward", _motion(vy=0.5))  # sideways is not forward
    assert judge("sideways_left", _motion(vy=0.5)) and not judge("sideways_left", _motion(vy=-0.5))
    diagonal = _motion(vx=0.4, vy=0.15)  # forward and to the left, as Bandai's walk-left takes
    assert judge("forward_left", diagonal) and not judge("sideways_left", diagonal)
    assert not judge("forward_left", _motion(vx=0.4, vy=-0.15)) and not judge("forward_left", _motion(vx=0.4))


def test_still_turns_and_hands():
    assert judge("still", _motion()) and not judge("still", _motion(yaw_rate=0.5))
    assert judge("turn_left", _motion(yaw_rate=0.5)) and not judge("turn_right", _motion(yaw_rate=0.5))
    assert judge("turn_right", _motion(yaw_rate=-0.5))
    left = _motion(dof=_arm_up("left"))
    assert judge("left_hand_up", left) and not judge("right_hand_up", left) and not judge("both_hands_up", left)
    both = _arm_up("left")
    both[[JOINT_NAMES.index("right_shoulder_pitch_joint"), JOINT_NAMES.index("right_elbow_joint")]] = [-2.8, 0.0]
    assert judge("both_hands_up", _motion(dof=both)) and not judge("left_hand_up", _motion())


def test_jump_and_bow():
    hop = _motion(z=lambda t: DEFAULT_ROOT_HEIGHT + 0.15 * np.maximum(0, np.sin(np.pi * (t - 1.5))) * (t < 2.5))
    assert judge("jump", hop) and not judge("jump", _motion())
    bowed = DEFAULT_DOF_POS.copy()
    bowed[JOINT_NAMES.index("waist_pitch_joint")] = 0.7
    assert judge("bow", _motion(dof=bowed)) and not judge("bow", _motion())
    squat = _motion(z=lambda t: DEFAULT_ROOT_HEIGHT - 0.3 * np.clip(t - 1.0, 0.0, 1.0))
    assert judge("low", squat) and not judge("low", _motion())
    assert not judge("low", _motion(vx=0.5, z=lambda t: DEFAULT_ROOT_HEIGHT - 0.3 * np.clip(t - 1.0, 0.0, 1.0)))


def test_kick_lifts_one_foot_without_walking_off():
    kicked = DEFAULT_DOF_POS.copy()
    kicked[JOINT_NAMES.index("right_hip_pitch_joint")] = -1.4  # leg swung forward, straight
    kicked[JOINT_NAMES.index("right_knee_joint")] = 0.0
    assert judge("kick", _motion(dof=kicked)) and not judge("kick", _motion())
    assert not judge("kick", _motion(vx=0.5, dof=kicked))  # kicking while walking 2 m is no kick on the spot
    hop = _motion(z=lambda t: DEFAULT_ROOT_HEIGHT + 0.3 * (t > 2.0))  # both feet up together: no kick
    assert not judge("kick", hop)


def test_the_checked_in_vocabulary_covers_every_behaviour(tmp_path):
    from pathlib import Path

    rows = read_vocabulary(Path(__file__).resolve().parents[2] / "bench" / "vocabulary.tsv")
    assert len(rows) >= 150 and {b for b, _ in rows} == set(JUDGES)
    bad = tmp_path / "bad.tsv"
    bad.write_text("fly\tflap your arms\n")
    with pytest.raises(ValueError, match="bad.tsv:1"):
        read_vocabulary(bad)


def test_a_file_counts_as_unseen_only_where_it_declares_itself_held_out(tmp_path):
    from textop.eval.behaviour import held_out, taught_phrasings

    rows = [("forward", "walk forward"), ("forward", "amble onwards")]
    tuned = tmp_path / "tuned.tsv"
    tuned.write_text("# written for tuning\nforward\twalk forward\nforward\tamble onwards\n")
    fresh = tmp_path / "fresh.tsv"
    fresh.write_text("# Held out: never tuned on\nforward\twalk forward\nforward\tamble onwards\n")
    assert not held_out(tuned) and held_out(fresh)
    assert taught_phrasings(tuned, rows) == ({"walk forward"}, {"amble onwards"})
    assert taught_phrasings(fresh, rows) == ({"walk forward"}, set())

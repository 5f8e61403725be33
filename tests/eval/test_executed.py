"""Judging what the robot executed: constructed recordings of a robot and its reference, one command span each."""

import numpy as np

from textop.eval.executed import Executed, format_table, judge_span, schedule, table
from textop.motion.motion import Motion
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT


def _path(x) -> Motion:
    """Standing pose moving along +x through positions ``x`` (one per frame)."""
    x = np.asarray(x, dtype=float)
    pos = np.stack([x, np.zeros_like(x), np.full_like(x, DEFAULT_ROOT_HEIGHT)], -1)
    return Motion(50.0, pos, np.tile([1.0, 0, 0, 0], (len(x), 1)), np.tile(DEFAULT_DOF_POS, (len(x), 1)))


FRAMES = np.arange(250)  # a 5-s command
NO_FALL = np.zeros(250, dtype=bool)


def test_a_robot_that_stood_where_its_reference_walked_fails_forward():
    walked, stood = _path(np.linspace(0, 2.5, 250)), _path(np.zeros(250))
    r = judge_span("forward", "walk forward", 0, stood, walked, FRAMES, NO_FALL)
    assert r.reference and not r.robot and r.robot_travel_m < 0.01 and r.reference_travel_m > 2.4
    assert judge_span("forward", "walk forward", 0, walked, walked, FRAMES, NO_FALL).robot


def test_a_robot_that_walked_on_after_stand_fails_still():
    r = judge_span("still", "stand still", 0, _path(np.linspace(0, 1.0, 250)), _path(np.zeros(250)), FRAMES, NO_FALL)
    assert r.reference and not r.robot and r.robot_travel_m > 0.9


def test_a_fall_fails_the_command_it_happens_in_even_where_the_motion_passes():
    fallen = NO_FALL.copy()
    fallen[200:] = True
    walked = _path(np.linspace(0, 2.5, 250))
    r = judge_span("forward", "walk forward", 0, walked, walked, FRAMES, fallen)
    assert r.fell and not r.robot and r.reference


def test_the_table_counts_per_behaviour_and_all():
    rs = [Executed("still", "stop", 0, True, True, False, False, 5.0, 0.1, 0.0, None),
          Executed("still", "halt", 0, False, True, False, False, 5.0, 0.9, 0.0, None),
          Executed("left_hand_up", "left hand up", 0, True, True, False, False, 5.0, 0.0, 0.0, -0.04)]  # fmt: skip
    t = table(rs)
    assert t["still"]["robot"] == 0.5 and t["still"]["travel_max_m"] == 0.9 and t["all"]["n"] == 3
    assert t["left_hand_up"]["wrist_error_median_m"] == -0.04 and t["still"]["wrist_error_median_m"] is None
    assert "left_hand_up" in format_table(t)


def test_the_typed_session_puts_a_stand_between_phrasings():
    assert schedule([("still", "stop"), ("forward", "go")], 5.0, 3.0) == [
        ("stand", 3.0), ("stop", 5.0), ("stand", 3.0), ("go", 5.0), ("stand", 3.0)]

"""The Bandai human feature of the DART+Retarget baseline: layout, exact inverse, invariances, bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from human_helpers import standing_human

from textop.baselines.human_features import BANDAI_JOINTS, NUM_JOINTS, HumanBandai, joint_index
from textop.geometry import quat_from_euler, quat_mul, rotate_z
from textop.motion.representations import get_representation


def _round_trip(rep, human):
    """Encode, decode from the first frame's xy and heading, compare with the clip; returns both."""
    feats = rep.encode(human)
    idx = joint_index(human.joint_names)
    pos, quat = human.positions[:, idx], human.orientations[:, idx]
    d = rep.decode_arrays(feats, pos[0, 0], rep.heading(quat[0, 0]))
    assert feats.shape == (human.num_frames - 1, rep.dim)
    np.testing.assert_allclose(d.body_pos, pos[:-1], atol=1e-9)
    np.testing.assert_allclose(d.root_pos, pos[:-1, 0], atol=1e-9)
    # same rotations: |<q, q'>| = 1 (the quaternion sign is free)
    np.testing.assert_allclose(np.abs((d.orientations * quat[:-1]).sum(-1)), 1.0, atol=1e-9)
    return feats, d, pos, quat


def test_registered_layout():
    rep = get_representation("human_bandai")
    assert isinstance(rep, HumanBandai) and rep.skeleton == "bandai" and rep.dim == 249
    assert rep.dof_slice is None and rep.contact_slice is None and not rep.window_relative
    widths = {k: s.stop - s.start for k, s in rep.slices.items()}
    assert widths == {"roll_pitch": 4, "dyaw": 1, "dpos": 3, "height": 1, "body_pos": 60, "body_rot": 120,
                      "body_vel": 60}  # fmt: skip
    assert len(BANDAI_JOINTS) == NUM_JOINTS == 21
    assert get_representation("ours").skeleton == "g1"


@pytest.mark.parametrize("kw", [{}, {"walk": 1.2, "turn": 0.8}, {"sway": 0.05, "turn": -2.5}])
def test_exact_round_trip_synthetic(kw):
    rep = get_representation("human_bandai")
    feats, d, pos, quat = _round_trip(rep, standing_human(60, **kw))
    # next_pose continues the integration: the root of the frame after the features (height of the last)
    nxt, yaw = rep.next_pose(feats, d, rep.heading(quat[0, 0]))
    np.testing.assert_allclose(nxt[:2], pos[-1, 0, :2], atol=1e-9)
    assert abs((yaw - rep.heading(quat[-1, 0]) + np.pi) % (2 * np.pi) - np.pi) < 1e-9


def test_heading_and_position_invariance():
    """Features do not depend on where the clip is or which way it faces (only the start pose does)."""
    rep = get_representation("human_bandai")
    h = standing_human(30, walk=1.0, turn=0.5)
    yaw = 1.3
    q = quat_from_euler(np.zeros(1), np.zeros(1), np.full(1, yaw))
    moved = replace(h, positions=rotate_z(np.asarray(yaw), h.positions) + [2.0, -1.0, 0.0],
                    orientations=quat_mul(q[:, None], h.orientations))  # fmt: skip
    np.testing.assert_allclose(rep.encode(moved), rep.encode(h), atol=1e-9)


def test_bad_input_is_reported():
    rep = get_representation("human_bandai")
    h = standing_human(10)
    with pytest.raises(ValueError, match="resample to 50 Hz"):
        rep.encode(replace(h, fps=30.0))
    with pytest.raises(ValueError, match="Hand_L"):
        joint_index([j for j in BANDAI_JOINTS if j != "Hand_L"])
    with pytest.raises(ValueError, match="numpy"):
        import torch

        rep.decode_arrays(torch.zeros(3, rep.dim), np.zeros(3), 0.0)
    with pytest.raises(TypeError, match="human skeleton"):
        rep.decode(np.zeros((3, rep.dim)), None)


def test_round_trip_on_a_bandai_bvh_file(tmp_path):
    """Through the BVH reader, resampled from 50 Hz: a constructed Bandai-named file (tests/human_helpers.py)."""
    from human_helpers import bandai_bvh

    from textop.baselines.human_data import bandai_subset, resample_human
    from textop.retarget.bvh import read_bvh

    raw = read_bvh(bandai_bvh(tmp_path / "walk.bvh.gz", frames=120, walk=0.8, raise_arm="right"))
    human = bandai_subset(resample_human(raw))
    assert human.fps == 50.0 and human.num_frames == int(np.floor((raw.num_frames - 1) / raw.fps * 50 + 1e-9)) + 1
    _round_trip(get_representation("human_bandai"), human)

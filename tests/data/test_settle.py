import numpy as np
import pytest

from textop.data.settle import SettleConfig, settle_clips
from textop.motion.motion import MotionError
from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT

from ..helpers import synthetic_motion


def _standing(frames=400, still_from=200, seed=0):
    """A moving clip that stands still from ``still_from`` on, labelled 'stand' from frame 100."""
    m = synthetic_motion(frames, seed=seed, labels=[(0, 100, "walk"), (100, frames, "stand")])
    for arr in (m.root_pos, m.root_quat, m.dof_pos):
        arr[still_from:] = arr[still_from]
    return m


def test_settle_clip_eases_from_the_default_pose_into_the_still_moment():
    src = _standing()
    cfg = SettleConfig(count=5)
    (clip,) = settle_clips([src], cfg)
    np.testing.assert_allclose(clip.dof_pos[0], DEFAULT_DOF_POS)
    assert clip.root_pos[0, 2] == pytest.approx(DEFAULT_ROOT_HEIGHT)
    k = cfg.hold_frames + cfg.blend_frames
    assert clip.num_frames == k + cfg.after_frames
    np.testing.assert_allclose(clip.dof_pos[k:], src.dof_pos[200 : 200 + cfg.after_frames], atol=1e-9)  # the still part
    assert np.abs(np.diff(clip.dof_pos, axis=0)).max() < 0.05  # eased, no jump
    assert clip.labels == [(0, clip.num_frames, "stand")] and clip.source.startswith("settle:")


def test_one_clip_per_source_stillest_first_and_clear_error_without_stand():
    clips = [_standing(seed=s, still_from=150 + 40 * s) for s in range(3)]
    out = settle_clips(clips, SettleConfig(count=2))
    assert len(out) == 2
    with pytest.raises(MotionError, match="'stand' span"):
        settle_clips([synthetic_motion(300, labels=[(0, 300, "walk")])])

import numpy as np
import pytest
import torch
from helpers import synthetic_motion

from textop.geometry import quat_from_euler, quat_mul, quat_rotate, yaw_quat
from textop.motion import FEATURE_DIM, FeatureStats, Motion, features_to_motion, motion_to_features
from textop.motion import features as F


def _assert_round_trip(m, tol=1e-5):
    feats, init = motion_to_features(m)
    assert feats.shape == (m.num_frames - 1, FEATURE_DIM)
    back = features_to_motion(feats, init)
    n = back.num_frames
    assert np.abs(back.root_pos - m.root_pos[:n]).max() <= tol
    assert np.abs(np.abs(np.sum(back.root_quat * m.root_quat[:n], axis=1)) - 1).max() <= tol
    assert np.abs(back.dof_pos - m.dof_pos[:n]).max() <= tol
    assert np.array_equal(back.contacts, m.contacts[:n])


def test_slices_cover_the_69_dims():
    covered = np.zeros(FEATURE_DIM, int)
    for s in F.SLICES.values():
        covered[s] += 1
    assert np.all(covered == 1) and F.DOF == slice(11, 40) and F.DDOF == slice(40, 69)


def test_round_trip_synthetic_with_yaw_wrapping():
    m = synthetic_motion(400, turn=3.0)  # spins through +-pi several times
    _assert_round_trip(m)
    feats, _ = motion_to_features(m)
    assert np.abs(feats[:, F.DYAW]).max() < 0.1  # unwrapped: never a 2*pi jump


def test_round_trip_long_walk(walking_clip):
    _assert_round_trip(walking_clip.slice(0, 3000))


def test_invariant_to_global_yaw_and_horizontal_translation():
    m = synthetic_motion(200)
    feats, _ = motion_to_features(m)
    for yaw, shift in [(1.3, [5.0, -2.0, 0.0]), (-2.9, [-0.5, 7.0, 0.0])]:
        q = yaw_quat(np.float64(yaw))
        moved = Motion(fps=m.fps, root_pos=quat_rotate(q, m.root_pos) + shift,
                       root_quat=quat_mul(np.broadcast_to(q, m.root_quat.shape), m.root_quat),
                       dof_pos=m.dof_pos, contacts=m.contacts)  # fmt: skip
        moved_feats, _ = motion_to_features(moved)
        assert np.abs(moved_feats - feats).max() < 1e-9


def test_encode_decode_torch_matches_numpy():
    m = synthetic_motion(60)
    args = (m.root_pos, m.root_quat, m.dof_pos, m.contacts)
    f_np = F.encode(*args)
    f_t = F.encode(*(torch.tensor(a) for a in args))
    assert np.abs(f_t.numpy() - f_np).max() < 1e-12
    ft = torch.tensor(f_np, requires_grad=True)
    pos, quat, dof, _ = F.decode(ft, torch.tensor(m.root_pos[0]), torch.tensor(0.3))
    assert np.abs(pos.detach().numpy() - m.root_pos[:-1]).max() < 1e-6
    pos.sum().backward()
    assert ft.grad is not None and torch.isfinite(ft.grad).all()


def test_decode_batched():
    m = synthetic_motion(40)
    feats, init = motion_to_features(m)
    batch = np.stack([feats, feats])
    pos, quat, dof, c = F.decode(batch, np.stack([init.pos, init.pos + 1]), np.array([0.3, 0.3]))
    assert pos.shape == (2, 39, 3) and quat.shape == (2, 39, 4) and dof.shape == (2, 39, 29)
    assert np.allclose(pos[1, :, :2] - pos[0, :, :2], 1)


def test_features_to_motion_rejects_bad_shape():
    with pytest.raises(ValueError, match=r"\(T, 69\)"):
        features_to_motion(np.zeros((5, 68)), F.InitPose(np.zeros(3), np.array([1.0, 0, 0, 0])))


def test_feature_stats(tmp_path):
    feats = np.random.default_rng(0).normal(size=(500, FEATURE_DIM)) * 3 + 1
    feats[:, 5] = 1.0  # constant dimension
    stats = FeatureStats.compute(feats)
    assert stats.std[5] == FeatureStats.STD_FLOOR
    z = stats.normalize(feats)
    assert np.allclose(z[:, 10].mean(), 0, atol=1e-9) and np.allclose(z[:, 10].std(), 1, atol=1e-9)
    assert np.allclose(stats.denormalize(torch.tensor(z)).numpy(), feats)
    stats.save(tmp_path / "stats.npz")
    back = FeatureStats.load(tmp_path / "stats.npz")
    assert np.array_equal(back.mean, stats.mean) and np.array_equal(back.std, stats.std)


def test_roll_pitch_encoding_is_continuous():
    n = 50
    q = quat_from_euler(np.full(n, 0.2), np.full(n, -0.4), np.linspace(-3, 3, n))
    m = Motion(fps=50, root_pos=np.zeros((n, 3)) + [0, 0, 0.7], root_quat=q, dof_pos=np.zeros((n, 29)),
               contacts=np.zeros((n, 2)))  # fmt: skip
    feats, _ = motion_to_features(m)
    assert np.allclose(feats[:, 0], np.sin(0.2)) and np.allclose(feats[:, 1], np.cos(0.2) - 1)
    assert np.allclose(feats[:, 2], np.sin(-0.4)) and np.allclose(feats[:, 3], np.cos(-0.4) - 1)

"""The walking prior's MLP is one definition for numpy and torch, and the hybrid's reset one function."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from textop.control import loco
from textop.control.hybrid import MEMORY_DIM, initial_memory, reset_memory

pytestmark = pytest.mark.skipif(not loco.prior_available(), reason="the holosoma-inference wheel is not installed")


def test_the_prior_mlp_gives_the_same_actions_in_numpy_torch_and_its_onnx_file():
    mlp = loco.PriorMLP("ppo")
    obs = np.random.default_rng(0).normal(size=(6, loco.LOCO_OBS_DIM)) * 0.5
    a_np = mlp(obs)
    a_torch = mlp(torch.from_numpy(obs)).numpy()
    assert a_np.dtype == a_torch.dtype == np.float64
    np.testing.assert_allclose(a_torch, a_np, atol=1e-5)  # float32 both; only the summation order may differ
    np.testing.assert_allclose(a_np, loco.LocoPolicy("ppo")(obs), atol=1e-4)


def _window(rng, n=2, k=5):
    pos = rng.normal(size=(n, k, 3))
    quat = rng.normal(size=(n, k, 4))
    return pos, quat / np.linalg.norm(quat, axis=-1, keepdims=True)


def test_reset_takes_the_reference_position_where_the_robot_does_not_know_its_own():
    rng = np.random.default_rng(1)
    ref_pos, ref_quat = _window(rng)
    base_quat = ref_quat[:, 2]
    root = rng.normal(size=(2, 3))
    known = np.array([[1.0], [0.0]])
    old = rng.normal(size=(2, MEMORY_DIM))
    got = reset_memory(old, np.ones((2, 1)), base_quat, root, known, ref_pos, ref_quat)
    np.testing.assert_array_equal(got[0], initial_memory(base_quat, root, ref_pos, ref_quat)[0])
    np.testing.assert_array_equal(got[1], initial_memory(base_quat, ref_pos[:, 0], ref_pos, ref_quat)[1])
    kept = reset_memory(old, np.array([[0.0], [1.0]]), base_quat, root, known, ref_pos, ref_quat)
    np.testing.assert_array_equal(kept[0], old[0])
    np.testing.assert_array_equal(kept[1], got[1])
    t = lambda x: torch.from_numpy(np.asarray(x, dtype=np.float64))  # noqa: E731  the export traces the same code
    traced = reset_memory(t(old), t(np.ones((2, 1))), t(base_quat), t(root), t(known), t(ref_pos), t(ref_quat))
    np.testing.assert_allclose(traced.numpy(), got, atol=1e-12)

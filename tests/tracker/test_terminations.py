"""Terminations fire exactly at the table's thresholds, and time-outs at the episode/clip end."""

from __future__ import annotations

import numpy as np
import torch

from textop.geometry import quat_from_euler
from textop.tracker import terms as T


def test_pelvis_height_threshold():
    ref = np.array([[0, 0, 0.8], [0, 0, 0.8]])
    rob = np.array([[0, 0, 0.8 - 0.249], [0, 0, 0.8 - 0.251]])
    np.testing.assert_array_equal(T.term_pelvis_height(rob, ref, 0.25), [False, True])


def test_ee_height_threshold_any_body():
    ref = np.zeros((2, 4, 3))
    rob = np.zeros((2, 4, 3))
    rob[0, 2, 2] = 0.49
    rob[1, 3, 2] = -0.51
    np.testing.assert_array_equal(T.term_ee_height(rob, ref, 0.5), [False, True])


def test_pelvis_orientation_projected_gravity_threshold():
    ref = np.tile([1.0, 0, 0, 0], (2, 1))
    # g_z seen from the pelvis is -cos(pitch): the 0.8 threshold sits at cos(pitch) = 0.2.
    pitch = np.array([np.arccos(0.21), np.arccos(0.19)])
    rob = quat_from_euler(np.zeros(2), pitch, np.zeros(2))
    np.testing.assert_array_equal(T.term_pelvis_ori(rob, ref, 0.8), [False, True])


def test_env_terminates_when_robot_drops(exact_env):
    env = exact_env
    qpos = env.sim.qpos.copy()
    qpos[1, 2] -= 0.3  # env 1: pelvis 0.3 m below its reference
    env.sim.set_qpos_qvel(np.array([1]), qpos[1], env.sim.qvel[1].copy())
    env.sim.update_kinematics([1])
    s = env.sim.read()
    ref = env.lib.frame(env.lib.rows(env.clip, env.frame))
    np.testing.assert_array_equal(env.terminations(s, ref), [False, True, False])


def test_time_out_at_clip_end_is_not_a_failure(exact_env):
    env = exact_env
    n_short = env.lib.clip_length[1]
    env.reset(np.array([2]), clip=np.array([1]), frame=np.array([n_short - 2]))
    zero = torch.zeros(3, 29)
    _, _, done, extras = env.step(zero)
    assert bool(done[2]) and bool(extras["time_outs"][2])
    assert env.episode_length[2] == 0  # auto-reset: a new episode at a sampled start
    assert env.frame[2] < env.lib.clip_length[env.clip[2]] - 1


def test_episode_length_limit(make_env):
    env = make_env(2, episode_s=0.1)  # 5 policy steps
    assert env.max_episode_length == 5
    zero = torch.zeros(2, 29)
    for _ in range(4):
        _, _, done, _ = env.step(zero)
        assert not done.any()
    _, _, done, extras = env.step(zero)
    assert done.all() and extras["time_outs"].all()
    assert np.all(env.episode_length == 0)

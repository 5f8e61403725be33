"""The training assist: forces toward the reference, a curriculum that fades it, none by default."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from textop.tracker.config import EnvConfig, preset


def test_assist_is_off_unless_the_cpu_preset_asks():
    assert not EnvConfig().assist.enabled
    assert not preset("paper").env.assist.enabled and not preset("filter").env.assist.enabled
    assert preset("cpu").env.assist.enabled


def test_assist_pulls_pelvis_and_torso_toward_the_reference(make_env):
    env = make_env(2)
    env.assist = 1.0
    sim = env.sim
    sim.qpos[:, 2] -= 0.1  # pelvis 10 cm below its reference, at rest
    sim.qvel[:] = 0.0
    sim.update_kinematics()
    xfrc = env.assist_wrench()
    pelvis, torso = env.anchor_idx + 1, env._torso_id
    assert np.all(xfrc[:, pelvis, 2] > 0.8 * env.cfg.assist.kp_pelvis * 0.1)  # lifts it
    mask = np.ones(xfrc.shape[1], dtype=bool)
    mask[[pelvis, torso]] = False
    assert np.all(xfrc[:, mask] == 0.0) and np.all(xfrc[:, :, 3:] == 0.0)  # forces only, two bodies
    env.assist = 0.5
    np.testing.assert_allclose(env.assist_wrench(), 0.5 * xfrc)


def test_assist_holds_up_a_robot_that_does_nothing(make_env):
    """With zero actions the G1 collapses within a second; the assist keeps the pelvis up."""
    heights = {}
    for assist in (0.0, 1.0):
        env = make_env(2, pelvis_height=False, pelvis_ori=False, ee_height=False)
        env.assist = assist
        for _ in range(50):
            env.step(torch.zeros(2, 29))
        heights[assist] = env.sim.qpos[:, 2].min()
    assert heights[0.0] < 0.5 < heights[1.0]


def test_assist_curriculum_fades_holds_and_switches_off(make_env):
    env = make_env(1)
    ac = env.cfg.assist
    ac.enabled, env.assist, ac.decay_iterations = True, 1.0, 10
    long_ep, short_ep = env.max_episode_length * 0.9, env.max_episode_length * ac.hold_below * 0.5
    assert env.update_assist(long_ep) == pytest.approx(0.9)
    assert env.update_assist(short_ep) == pytest.approx(0.9)  # held while the policy catches up
    for _ in range(20):
        env.update_assist(long_ep)
    assert env.assist == 0.0
    assert env.update_assist(short_ep) == 0.0  # off for good

"""Observation/reward/termination terms: dimensions, frames, and a robot placed on its reference."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from textop.geometry import quat_from_euler, quat_mul, quat_rotate, yaw_quat
from textop.robot import DEFAULT_DOF_POS, KEY_BODIES
from textop.tracker import terms as T
from textop.tracker.env import obs_layout


def test_layout_matches_paper_table():
    lay = obs_layout(5)
    assert lay.actor_dim == 431
    assert lay.critic_dim == 557
    assert dict(lay.critic)["key_body_pos_b"] == 3 * len(KEY_BODIES) == 42
    assert dict(lay.critic)["key_body_ori_b"] == 84


def test_env_observation_shapes(exact_env):
    obs = exact_env.get_observations()
    assert tuple(obs["actor"].shape) == (3, 431)
    assert tuple(obs["critic"].shape) == (3, 557)
    # The actor part of the critic input is the same (noise-free here) vector.
    np.testing.assert_allclose(obs["critic"][:, :431].numpy(), obs["actor"].numpy())


def test_robot_on_reference_gives_zero_errors_and_max_rewards(exact_env):
    env = exact_env
    s = env.sim.read()
    ref = env.lib.frame(env.lib.rows(env.clip, env.frame))
    r = env.reward_terms(s, ref, env.default_pos + 0.0)
    for k in ("pelvis_pos", "pelvis_ori", "body_pos", "body_ori"):
        np.testing.assert_allclose(r[k], 1.0, atol=1e-9, err_msg=k)
    # Body velocities: MuJoCo's J(q) qdot vs central differences of the reference FK.
    assert np.all(r["body_lin_vel"] > 0.995) and np.all(r["body_ang_vel"] > 0.999)
    for k in ("action_rate", "joint_limit", "undesired_contact", "overspeed", "soft_landing"):
        np.testing.assert_allclose(r[k], 0.0, err_msg=k)
    assert not env.terminations(s, ref).any()
    obs = env.compute_observations(s)["critic"].numpy()
    lay = dict(obs_layout(5).actor)
    o = 2 * 29 * 5
    np.testing.assert_allclose(obs[:, o : o + 3], 0.0, atol=1e-6)  # reference pelvis at the base, step t
    np.testing.assert_allclose(obs[:, o + 15 : o + 21], np.tile([1, 0, 0, 0, 1, 0], (3, 1)), atol=1e-6)
    assert lay["ref_anchor_pos_b"] == 15
    # Future reference pelvis positions move forward (the clip walks +x in its own heading frame).
    assert np.all(obs[:, o + 12] > obs[:, o + 3])
    # joint_pos_rel = reference - default pose; reference joints at step t.
    np.testing.assert_allclose(obs[:, 431 - 87 : 431 - 58], ref["dof_pos"] - DEFAULT_DOF_POS, atol=1e-6)
    np.testing.assert_allclose(obs[:, :29], ref["dof_pos"], atol=1e-6)


def test_anchor_position_is_in_the_base_frame():
    base_q = yaw_quat(np.array([np.pi / 2]))  # robot faces +y
    pos = T.obs_ref_anchor_pos_b(np.zeros((1, 3)), base_q, np.array([[[1.0, 0.0, 0.0]]]))
    np.testing.assert_allclose(pos, [[0.0, -1.0, 0.0]], atol=1e-12)  # world +x is the robot's right
    ori = T.obs_ref_anchor_ori_b(base_q, base_q[:, None, :])
    np.testing.assert_allclose(ori, [[1, 0, 0, 0, 1, 0]], atol=1e-12)


def test_projected_gravity_and_base_velocity_frames():
    upright = np.array([[1.0, 0, 0, 0]])
    np.testing.assert_allclose(T.obs_projected_gravity(upright), [[0, 0, -1]])
    tilted = quat_from_euler(np.array([np.pi / 2]), np.array([0.0]), np.array([0.0]))  # rolled 90 deg
    np.testing.assert_allclose(T.obs_projected_gravity(tilted), [[0, -1, 0]], atol=1e-12)
    q = yaw_quat(np.array([np.pi / 2]))
    lin, ang = T.obs_base_lin_vel(q, np.array([[0.0, 1.0, 0.0]])), T.obs_base_ang_vel(q, np.array([[0.0, 0.0, 2.0]]))
    np.testing.assert_allclose(np.concatenate([lin, ang], -1), [[1.0, 0, 0, 0, 0, 2.0]], atol=1e-12)


def test_relative_targets_follow_robot_heading():
    rng = np.random.default_rng(0)
    ref_pos = rng.normal(size=(2, 14, 3))
    ref_quat = quat_from_euler(*rng.normal(size=(3, 2, 14)))
    ref_anchor_pos, ref_anchor_quat = ref_pos[:, 0], ref_quat[:, 0]
    # The robot is the reference turned by 0.7 rad about z and moved in xy.
    d = yaw_quat(np.full(2, 0.7))
    shift = np.array([1.0, -2.0, 0.0])
    rob_pos = quat_rotate(d[:, None], ref_pos) + shift
    rob_quat = quat_mul(np.broadcast_to(d[:, None], ref_quat.shape), ref_quat)
    tpos, tquat = T.relative_body_targets(rob_pos[:, 0], rob_quat[:, 0], ref_anchor_pos, ref_anchor_quat, ref_pos,
                                          ref_quat)  # fmt: skip
    np.testing.assert_allclose(tpos, rob_pos, atol=1e-9)
    np.testing.assert_allclose(T.rew_body_ori(rob_quat, tquat, 0.4), 1.0, atol=1e-9)


def test_reward_values_by_hand():
    np.testing.assert_allclose(T.rew_pelvis_pos(np.zeros((1, 3)), np.array([[0.3, 0, 0]]), 0.3), np.exp(-1))
    np.testing.assert_allclose(T.rew_action_rate(np.ones((1, 29)), np.zeros((1, 29))), 29.0)
    lim = np.tile([-1.0, 1.0], (29, 1))
    q = np.zeros((1, 29))
    q[0, 3] = 1.5
    q[0, 4] = -1.25
    np.testing.assert_allclose(T.rew_joint_limit(q, lim), 0.75)
    np.testing.assert_allclose(T.rew_overspeed(np.full((1, 29), -21.0), 20.0), 29.0)
    np.testing.assert_allclose(T.rew_overeffort(np.array([[30.0, -5.0]]), np.array([25.0, 10.0])), 0.2)
    np.testing.assert_allclose(T.rew_undesired_contact(np.array([[0.5, 2.0, 3.0]]), 1.0), 2.0)
    c = np.array([[True, False]])
    np.testing.assert_allclose(T.rew_feet_slide(np.array([[[3.0, 4.0, 9.0], [1.0, 1.0, 0]]]), c), 5.0)
    np.testing.assert_allclose(T.rew_soft_landing(np.array([[400.0, 300.0]]), np.array([[True, True]]),
                                                  np.array([[False, True]])), 400.0)  # fmt: skip


@pytest.mark.parametrize("weight_off", ["body_pos", "action_rate"])
def test_terms_toggle_from_config(exact_env, weight_off):
    env = exact_env
    s = env.sim.read()
    ref = env.lib.frame(env.lib.rows(env.clip, env.frame))
    terms = env.reward_terms(s, ref, env.default_pos)
    terms["action_rate"] = np.ones(3)
    before = env.combine_rewards(terms)
    setattr(env.cfg.rewards, weight_off, 0.0)
    after = env.combine_rewards(terms)
    w = {"body_pos": 1.0, "action_rate": -0.1}[weight_off]
    np.testing.assert_allclose(before - after, w * terms[weight_off] * env.dt)


def test_step_advances_reference_and_rewards_compare_next_frame(exact_env):
    env = exact_env
    f0 = env.frame.copy()
    ref = env.lib.frame(env.lib.rows(env.clip, env.frame + 1))
    target = ref["dof_pos"]

    from textop.robot import ACTION_SCALE

    obs, rew, done, extras = env.step(torch.from_numpy((target - env.default_pos) / ACTION_SCALE))
    np.testing.assert_array_equal(env.frame, f0 + 1)
    assert rew.shape == (3,) and not done.any()
    s = env.sim.read()
    r = env.reward_terms(s, env.lib.frame(env.lib.rows(env.clip, env.frame)), target)
    assert np.all(r["body_pos"] > 0.9)  # one 20 ms step under PD toward the next frame stays close


def test_a_walk_clip_on_reference(walking_clip):
    """A long generated walk: the robot placed on random frames matches them (up to soft-limit clipping)."""
    import dataclasses

    from textop.tracker.config import EnvConfig, ResetConfig
    from textop.tracker.env import TrackingEnv
    from textop.tracker.motion_lib import MotionLibrary

    lib = MotionLibrary([("walk", walking_clip.slice(0, 1500))])
    cfg = EnvConfig(num_envs=4)
    cfg.reset = ResetConfig(0.0, 0.0, 0.0, 0.0, (0.0,) * 6, 0.0)
    cfg.dr = dataclasses.replace(cfg.dr, enabled=False)
    cfg.obs = dataclasses.replace(cfg.obs, noise=False)
    cfg.sim = dataclasses.replace(cfg.sim, nthread=1)
    env = TrackingEnv(cfg, lib, seed=0)
    try:
        env.reset(np.arange(4), clip=np.zeros(4, dtype=np.int64), frame=np.array([300, 600, 900, 1200]))
        s = env.sim.read()
        ref = lib.frame(lib.rows(env.clip, env.frame))
        r = env.reward_terms(s, ref, env.default_pos)
        np.testing.assert_allclose(r["pelvis_pos"], 1.0, atol=1e-9)
        np.testing.assert_allclose(r["pelvis_ori"], 1.0, atol=1e-9)
        assert np.all(r["body_pos"] > 0.99) and np.all(r["body_ori"] > 0.95)
        assert np.all(r["body_lin_vel"] > 0.95)
        assert not env.terminations(s, ref).any()
        # Feet of a walking reference are near the floor (LAFAN1-G1 feet float ~1 cm): after a short
        # drop the contact sensors see the weight on them.
        for _ in range(6):
            env.step(torch.zeros(4, 29))
        assert np.all(env.sim.read().foot_force.sum(axis=1) > 50.0)
    finally:
        env.close()

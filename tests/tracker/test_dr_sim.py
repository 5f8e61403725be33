"""Physics backend and domain randomisation: ranges, contact sensing, body velocities."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT, load_model
from textop.tracker.config import SimConfig
from textop.tracker.env import restitution_to_dampratio
from textop.tracker.sim import STATE_SPEC, BatchSim, build_model


def test_training_model_matches_robot_model():
    m, ref = build_model(SimConfig()), load_model(floor=True, actuators=True)
    assert (m.nq, m.nv, m.nu) == (ref.nq, ref.nv, ref.nu)
    np.testing.assert_allclose(m.body_mass, ref.body_mass)
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], ref.actuator_gainprm[:, 0])
    np.testing.assert_allclose(m.actuator_forcerange, ref.actuator_forcerange)
    assert m.nmesh == 0  # visual meshes dropped


def test_standing_contacts_and_velocities():
    sim = BatchSim(2, SimConfig(nthread=2))
    q = np.zeros(36)
    q[2], q[3], q[7:] = DEFAULT_ROOT_HEIGHT + 0.02, 1.0, DEFAULT_DOF_POS
    qd = np.zeros(35)
    qd[0], qd[5] = 0.3, 0.5  # moving forward and turning
    sim.set_qpos_qvel(np.arange(2), q, qd)
    for _ in range(10):
        sim.step(np.tile(DEFAULT_DOF_POS, (2, 1)))
    st = sim.read()
    weight = sim.base_model.body_mass.sum() * 9.81
    assert 0.5 * weight < st.foot_force[0].sum() < 2.0 * weight  # feet carry the robot
    assert np.all(st.body_contact_force < 1.0)  # nothing else touches
    m, d = sim.base_model, mujoco.MjData(sim.base_model)
    mujoco.mj_setState(m, d, sim.state[0], STATE_SPEC)
    mujoco.mj_forward(m, d)
    v = np.zeros(6)
    for b in (1, 5, 16, 29):
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, b + 1, v, 0)
        np.testing.assert_allclose(st.body_ang_vel[0, b], v[:3], atol=1e-9)
        np.testing.assert_allclose(st.body_lin_vel[0, b], v[3:], atol=1e-9)
    np.testing.assert_allclose(st.body_pos[0], d.xpos[1:], atol=1e-12)
    # Both envs got the same start and the same targets: the thread pool is deterministic.
    np.testing.assert_allclose(sim.state[0, 1:], sim.state[1, 1:])
    sim.close()


def test_restitution_mapping():
    np.testing.assert_allclose(restitution_to_dampratio(np.array([0.0])), [1.0])
    z = restitution_to_dampratio(np.array([0.5]))
    np.testing.assert_allclose(np.exp(-z * np.pi / np.sqrt(1 - z**2)), [0.5], rtol=1e-9)


def test_domain_randomisation_ranges(make_env):
    env = make_env(16, dr=True)
    env.randomize(np.arange(16))
    dr = env.cfg.dr
    v = env.dr_values
    assert np.all((v["static_friction"] >= 0.3) & (v["static_friction"] <= 1.6))
    assert np.all((v["dynamic_friction"] >= 0.3) & (v["dynamic_friction"] <= 1.2))
    assert np.all((v["restitution"] >= 0.0) & (v["restitution"] <= 0.5))
    assert np.all(np.abs(v["torso_com"]) <= [0.025, 0.05, 0.05])
    assert np.abs(env.default_pos - DEFAULT_DOF_POS).max() <= 0.01
    assert np.abs(env.default_pos - DEFAULT_DOF_POS).max() > 0.0
    g, torso = env._robot_geoms, env._torso_id
    for i in range(16):
        m = env.sim.models[i]
        mu = min(v["static_friction"][i], v["dynamic_friction"][i])
        np.testing.assert_allclose(m.geom_friction[g, 0], mu)
        np.testing.assert_allclose(m.body_ipos[torso] - env._nominal["ipos"][torso], v["torso_com"][i])
        assert 0.2 <= m.geom_solref[g[0], 1] <= 1.0
    assert len({float(env.sim.models[i].geom_friction[g[0], 0]) for i in range(16)}) == 16  # per-env values
    assert np.all((env.push_timer >= dr.push_interval_s[0]) & (env.push_timer <= dr.push_interval_s[1]))


def test_push_changes_root_velocity(make_env):
    env = make_env(4, dr=True)
    env.push_timer[:] = [0.01, 5.0, 0.01, 5.0]
    before = env.sim.qvel[:, :6].copy()
    env._push(np.ones(4, dtype=bool))
    dv = env.sim.qvel[:, :6] - before
    assert np.all(np.abs(dv[[0, 2], :3]) <= [0.5, 0.5, 0.2]) and np.abs(dv[[0, 2]]).sum() > 0
    np.testing.assert_allclose(dv[[1, 3]], 0.0)
    assert np.all(env.push_timer[[0, 2]] >= 1.0)


def test_dr_curriculum_starts_at_nominal_physics_and_widens_only_on_long_episodes(make_env):
    env = make_env(8, dr=True)
    env.cfg.dr = dataclasses.replace(env.cfg.dr, curriculum=True, curriculum_iterations=4, curriculum_hold_below=0.5)
    env.dr_scale = 0.0
    env.randomize(np.arange(8))
    nominal = env._nominal["friction"][env._robot_geoms, 0].min()
    np.testing.assert_allclose(env.dr_values["static_friction"], nominal)
    np.testing.assert_allclose(env.dr_values["torso_com"], 0.0)
    np.testing.assert_allclose(env.default_pos, np.tile(DEFAULT_DOF_POS, (8, 1)))
    env.push_timer[:] = 0.0
    before = env.sim.qvel[:, :6].copy()
    env._push(np.ones(8, dtype=bool))
    np.testing.assert_allclose(env.sim.qvel[:, :6], before)  # no push at scale 0
    assert env.update_dr_scale(0.4 * env.max_episode_length) == 0.0  # short episodes: held
    assert env.update_dr_scale(0.6 * env.max_episode_length) == 0.25
    for _ in range(5):
        env.update_dr_scale(env.max_episode_length)
    assert env.dr_scale == 1.0
    env.randomize(np.arange(8))
    assert len(set(env.dr_values["static_friction"].round(6))) == 8  # the full ranges again

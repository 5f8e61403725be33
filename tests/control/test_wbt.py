"""holosoma's whole-body tracking policy as ``--controller wbt``: its contract (input order, one-step lag,
orientation layout, action scales), the torch rebuild of its actor, the single-file export, and that it stands
and tracks in our MuJoCo G1."""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from textop.control import wbt as W
from textop.robot import (
    BODY_NAMES,
    DAMPING,
    DEFAULT_DOF_POS,
    EFFORT_LIMIT,
    JOINT_NAMES,
    STIFFNESS,
    fk_mujoco,
)
from textop.robot.state import JointCommand, ReferenceWindow, RobotState, window_from_motion

LISTED = ["motion_command", "motion_ref_ori_b", "base_ang_vel", "dof_pos", "dof_vel", "actions"]  # holosoma's list


def _random_quat(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _standing_window() -> ReferenceWindow:
    return ReferenceWindow(root_pos=np.array([[0.0, 0.0, 0.76]]), root_quat=np.array([[1.0, 0.0, 0.0, 0.0]]),
                           dof_pos=DEFAULT_DOF_POS[None].copy(), dof_vel=np.zeros((1, 29)))  # fmt: skip


def _sim():
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.sim import build_model

    sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
    sim.start()
    return sim


@pytest.fixture(scope="module")
def policy():
    return W.WbtPolicy()


@pytest.fixture(scope="module")
def dance():
    from textop.tracker.wbt_export import embedded_dance

    return embedded_dance()


def test_the_files_contract_matches_the_g1_tables(policy):
    assert W.OBS_DIM == 154 and [n for n, _ in W.OBS_TERMS] == sorted(n for n, _ in W.OBS_TERMS)
    np.testing.assert_allclose(policy.kp, STIFFNESS, atol=1e-6)
    np.testing.assert_allclose(policy.kd, DAMPING, atol=1e-6)
    np.testing.assert_allclose(W.WBT_ACTION_SCALE, 0.25 * EFFORT_LIMIT / STIFFNESS, rtol=1e-12)
    # holosoma's G1 table (config_values/robot.py), which it falls back to: this file has no action_scale metadata.
    assert "action_scale" not in policy.meta
    np.testing.assert_allclose(W.WBT_ACTION_SCALE[[0, 1, 4, 15, 20]],
                               [0.547546465219, 0.350661466378, 0.438577313919, 0.438577313919, 0.0745008703252],
                               rtol=1e-9)  # fmt: skip
    targets = W.action_targets(np.full((1, 29), 200.0))  # clipped at 100
    np.testing.assert_allclose(targets[0], DEFAULT_DOF_POS + 100.0 * W.WBT_ACTION_SCALE)


def test_the_torso_orientation_is_the_pelvis_through_the_waist_joints():
    rng = np.random.default_rng(0)
    quat, dof = _random_quat(rng, 6), rng.normal(size=(6, 29)) * 0.5
    _, body_quat = fk_mujoco(np.zeros((6, 3)), quat, dof)
    ours = W.torso_quat(quat, dof)
    np.testing.assert_allclose(np.abs((ours * body_quat[:, BODY_NAMES.index("torso_link")]).sum(-1)), 1.0, atol=1e-12)


def test_the_orientation_term_is_two_matrix_columns_row_by_row_after_removing_the_start_yaws():
    yaw = 0.7
    robot = np.array([[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]])  # turned by 0.7 rad at the start
    np.testing.assert_allclose(W.ref_ori_b(W.remove_yaw(robot, np.array([yaw])), np.array([[1.0, 0, 0, 0]])),
                               [[1, 0, 0, 1, 0, 0]], atol=1e-12)  # fmt: skip
    pitch = 0.4  # reference torso pitched forward: R = Ry(0.4), columns 0 and 1 read row by row
    ref = np.array([[np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0]])
    c, s = np.cos(pitch), np.sin(pitch)
    np.testing.assert_allclose(W.ref_ori_b(np.array([[1.0, 0, 0, 0]]), ref), [[c, 0, 0, 1, -s, 0]], atol=1e-12)
    np.testing.assert_allclose(W.ref_ori_b(np.array([[1.0, 0, 0, 0]]), ref, "columns"), [[c, 0, -s, 0, 1, 0]],
                               atol=1e-12)  # fmt: skip


def _step_inputs(rng):
    state = (DEFAULT_DOF_POS[None] + rng.normal(size=(1, 29)) * 0.1, rng.normal(size=(1, 29)) * 0.5,
             _random_quat(rng, 1), rng.normal(size=(1, 3)) * 0.3)  # fmt: skip
    ref = (_random_quat(rng, 1), DEFAULT_DOF_POS[None] + rng.normal(size=(1, 29)) * 0.2, rng.normal(size=(1, 29)))
    return state, ref


def test_a_permuted_input_order_or_a_missing_lag_changes_the_action(policy):
    rng = np.random.default_rng(1)
    state, ref0 = _step_inputs(rng)
    memory = W.initial_memory(state[2], state[0], *ref0)
    _, _, memory = W.wbt_step(policy, *state, *ref0, memory)  # tick 0: memory now holds frame 0
    _, ref1 = _step_inputs(rng)
    a = W.wbt_step(policy, *state, *ref1, memory)[1]
    assert np.abs(a - W.wbt_step(policy, *state, *ref1, memory, order=LISTED)[1]).max() > 0.1
    assert np.abs(a - W.wbt_step(policy, *state, *ref1, memory, lag=False)[1]).max() > 0.1
    # With the lag, tick 1 sees frame 0 exactly as a lag-free step fed frame 0 would.
    np.testing.assert_allclose(a, W.wbt_step(policy, *state, *ref0, memory, lag=False)[1], atol=1e-9)
    # ...and the observation is laid out in sorted order: actions first, the reference's joints at 90:119.
    seen = []

    def spy(obs):
        seen.append(obs)
        return np.zeros((len(obs), 29))

    W.wbt_step(spy, *state, *ref1, memory)
    obs = seen[0][0]
    assert obs.shape == (154,)
    np.testing.assert_allclose(obs[:29], W.split_memory(memory)["last_action"][0])
    np.testing.assert_allclose(obs[29:32], state[3][0])
    np.testing.assert_allclose(obs[32:61], state[0][0] - DEFAULT_DOF_POS)
    np.testing.assert_allclose(obs[90:119], ref0[1][0])


def test_the_rebuilt_torch_actor_equals_the_onnx_actions(policy):
    import torch

    from textop.tracker.wbt_export import build_wbt_actor

    actor = build_wbt_actor()
    rng = np.random.default_rng(2)
    obs = rng.normal(size=(16, 154)) * np.r_[np.full(29, 2.0), np.full(3, 0.5), np.full(29, 0.3), np.full(29, 2.0),
                                              np.full(58, 0.5), np.full(6, 0.5)]  # fmt: skip
    with torch.no_grad():
        ours = actor(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(ours, policy(obs), atol=1e-5, rtol=0)
    widths = [m.out_features for m in actor.net if isinstance(m, torch.nn.Linear)]
    assert widths == [512, 256, 128, 29] and {n for n, _ in actor.named_buffers()} == {"obs_mean", "obs_div"}


def test_the_embedded_dance_is_the_files_own_reference(dance):
    """Taken back to the pelvis, the dance's torso orientation through FK gives the file's ref_quat again."""
    from textop.geometry import xyzw_to_wxyz
    from textop.onnx_io import session

    sess = session(W.wbt_path())
    for t in (0, 1234, 5000):
        out = dict(zip([o.name for o in sess.get_outputs()],
                       sess.run(None, {"obs": np.zeros((1, 154), np.float32),
                                       "time_step": np.array([[t]], np.float32)}), strict=True))  # fmt: skip
        np.testing.assert_allclose(dance.dof_pos[t], out["joint_pos"][0], atol=1e-6)
        pos, quat = fk_mujoco(dance.root_pos[t : t + 1], dance.root_quat[t : t + 1], dance.dof_pos[t : t + 1])
        torso = BODY_NAMES.index("torso_link")
        np.testing.assert_allclose(pos[0, torso], out["ref_pos_xyz"][0], atol=1e-5)
        assert abs(abs(float(quat[0, torso] @ xyzw_to_wxyz(out["ref_quat_xyzw"])[0])) - 1) < 1e-6


def test_the_controller_stands_the_simulated_g1_on_a_standing_reference_without_a_base_position():
    sim = _sim()
    ctrl = W.WbtController()
    assert ctrl.name == "wbt" and ctrl.window == 1
    ref = _standing_window()
    ctrl.reset(sim.read_state(), ref)
    for _ in range(200):  # 4 s
        state = sim.read_state()
        cmd = ctrl.act(RobotState(state.time, state.dof_pos, state.dof_vel, state.base_quat, state.base_ang_vel), ref)
        assert isinstance(cmd, JointCommand)
        sim.send(cmd)
        sim.advance(0.02)
    end = sim.read_state()
    assert end.root_pos[2] > 0.7, end.root_pos
    assert np.hypot(*end.root_pos[:2]) < 0.2, end.root_pos
    error = np.abs(end.dof_pos - DEFAULT_DOF_POS)
    assert error.mean() < 0.08 and error.max() < 0.3, error  # it stands a little straighter-kneed (0.47 vs 0.67)


def _track(dance, start_s: float, seconds: float, **step_kwargs) -> tuple[float | None, float]:
    """(time it lost the reference or None, MPJPE relative to the pelvis in mm) of ``seconds`` of the dance."""
    from textop.tracker.metrics import mpjpe

    a, n = int(start_s * 50), int(seconds * 50)
    sim, policy = _sim(), W.WbtPolicy()
    sim.data.qpos[:3], sim.data.qpos[3:7], sim.data.qpos[7:36] = dance.root_pos[a], dance.root_quat[a], dance.dof_pos[a]
    mujoco.mj_forward(sim.model, sim.data)
    state, ref = sim.read_state(), window_from_motion(dance, a, 1)
    memory = W.initial_memory(state.base_quat[None], state.dof_pos[None], ref.root_quat, ref.dof_pos, ref.dof_vel)
    ref_pos, _ = fk_mujoco(dance.root_pos[a : a + n], dance.root_quat[a : a + n], dance.dof_pos[a : a + n])
    pos = []
    for i in range(n):
        state = sim.read_state()
        pos.append(sim.data.xpos[1:].copy())
        if abs(state.root_pos[2] - dance.root_pos[a + i, 2]) > 0.25:
            return i / 50, mpjpe(np.stack(pos), ref_pos[: len(pos)])
        ref = window_from_motion(dance, a + i, 1)
        q, _, memory = W.wbt_step(policy, state.dof_pos[None], state.dof_vel[None], state.base_quat[None],
                                  state.base_ang_vel[None], ref.root_quat, ref.dof_pos, ref.dof_vel, memory,
                                  **step_kwargs)  # fmt: skip
        sim.send(JointCommand(q=q[0], kp=policy.kp, kd=policy.kd))
        sim.advance(0.02)
    return None, mpjpe(np.stack(pos), ref_pos)


def test_it_tracks_its_own_dance_and_the_column_order_does_not(dance):
    """The behavioural check of the orientation layout: rows track the dance, columns fall within a second."""
    lost, err = _track(dance, 26.0, 4.0)
    assert lost is None and err < 60.0, (lost, err)
    lost, _ = _track(dance, 26.0, 4.0, layout="columns")
    assert lost is not None and lost < 2.0, lost


def test_the_exported_file_equals_the_python_controller(tmp_path, dance):
    import onnx

    from textop.runtime.controller import make_controller, resolve_controller
    from textop.tracker.wbt_export import export_wbt

    path = export_wbt(tmp_path / "wbt.onnx")
    meta = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
    assert "Apache-2.0" in meta["embedded_policy_license"] and meta["format"] == W.FORMAT
    assert meta["joint_names"].split(",") == list(JOINT_NAMES) and meta["reference_lag"].startswith("1")
    np.testing.assert_allclose([float(v) for v in meta["action_scale"].split(",")], W.WBT_ACTION_SCALE, rtol=1e-8)
    assert not {"time_step", "obs"} & {i.name for i in onnx.load(str(path)).graph.input}  # no embedded dance input
    assert resolve_controller("auto", policy=path) == "wbt"
    ex = make_controller("wbt", policy=path)
    assert isinstance(ex, W.ExportedWbtController) and isinstance(make_controller("wbt"), W.WbtController)
    from textop.tracker.evaluate import ExportedWbtDriver, WbtDriver, make_driver

    # `textop track eval --controller wbt --policy FILE` evaluates that file (it had silently run the shipped policy)
    assert isinstance(make_driver("wbt", path), ExportedWbtDriver) and isinstance(make_driver("wbt"), WbtDriver)
    assert isinstance(make_driver("wbt", __file__), WbtDriver)  # another file is the tracker row's policy
    py = W.WbtController()
    sim = _sim()
    sim.data.qpos[:3], sim.data.qpos[3:7], sim.data.qpos[7:36] = dance.root_pos[0], dance.root_quat[0], dance.dof_pos[0]
    mujoco.mj_forward(sim.model, sim.data)
    state = sim.read_state()
    py.reset(state, window_from_motion(dance, 0, 1))
    ex.reset(state, window_from_motion(dance, 0, 1))
    worst = 0.0
    for i in range(150):
        state, ref = sim.read_state(), window_from_motion(dance, i, 1)
        a, b = py.act(state, ref), ex.act(state, ref)
        worst = max(worst, float(np.abs(a.q - b.q).max()))
        sim.send(a)
        sim.advance(0.02)
    assert worst <= 1e-5, worst
    np.testing.assert_allclose(ex.action, py.action, atol=1e-4)
    assert np.abs(py.action).max() > 0.5  # it danced: the comparison covered real actions
    np.testing.assert_allclose(ex.kp, py.kp, rtol=1e-8)


def test_the_deploy_layer_imports_no_torch_and_no_training_or_runtime_code():
    code = ("import sys; from textop.control.wbt import WbtController; WbtController(); "
            "bad = [m for m in sys.modules if m == 'torch' or m.startswith(('textop.tracker', 'textop.runtime'))]; "
            "sys.exit(f'deploy layer imported {bad}' if bad else 0)")  # fmt: skip
    subprocess.run([sys.executable, "-c", code], check=True)

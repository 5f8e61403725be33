"""The locomotion-backed controller: the prior's contract, what it observes, and that it walks where the
reference walks (short closed-loop runs in MuJoCo)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from textop.robot import ARM_JOINTS, DAMPING, DEFAULT_DOF_POS, STIFFNESS
from textop.robot.state import JointCommand, ReferenceWindow, RobotState
from textop.runtime import loco
from textop.runtime.hybrid import HybridConfig, HybridController, hybrid_step, initial_memory, split_memory


def _standing_state(dof=None) -> RobotState:
    dof = DEFAULT_DOF_POS.copy() if dof is None else dof
    return RobotState(time=0.0, dof_pos=dof, dof_vel=np.zeros(29), base_quat=np.array([1.0, 0, 0, 0]),
                      base_ang_vel=np.zeros(3), root_pos=np.array([0.0, 0.0, 0.76]),
                      root_lin_vel=np.zeros(3))  # fmt: skip


def _window(vx=0.0, k=5, dof=None, start=0.0) -> ReferenceWindow:
    t = start + np.arange(k) * 0.02
    pos = np.stack([vx * t, np.zeros(k), np.full(k, 0.76)], -1)
    return ReferenceWindow(root_pos=pos, root_quat=np.tile([1.0, 0, 0, 0], (k, 1)),
                           dof_pos=np.tile(DEFAULT_DOF_POS if dof is None else dof, (k, 1)),
                           dof_vel=np.zeros((k, 29)))  # fmt: skip


def test_the_priors_contract_matches_the_g1_tables():
    pol = loco.LocoPolicy("ppo")
    np.testing.assert_allclose(pol.kp, STIFFNESS, atol=1e-6)
    np.testing.assert_allclose(pol.kd, DAMPING, atol=1e-6)
    assert loco.LOCO_OBS_DIM == 100
    names = [n for n, _, _ in loco.LOCO_OBS_TERMS]
    assert names == sorted(names)
    np.testing.assert_allclose(pol.command_low, -1.0)
    np.testing.assert_allclose(pol.command_high, 1.0)


def test_a_permuted_observation_order_changes_the_action():
    pol = loco.LocoPolicy("ppo")
    rng = np.random.default_rng(0)
    terms = {n: rng.normal(size=(1, w)) * 0.3 for n, w, _ in loco.LOCO_OBS_TERMS}
    listed = ["base_ang_vel", "projected_gravity", "command_lin_vel", "command_ang_vel", "dof_pos", "dof_vel",
              "actions", "sin_phase", "cos_phase"]  # fmt: skip
    a = pol(loco.loco_observation(terms))
    b = pol(loco.loco_observation(terms, order=listed))
    assert np.abs(a - b).max() > 0.1
    obs = loco.loco_observation(terms)
    np.testing.assert_allclose(obs[0, :29], terms["actions"][0])  # sorted: actions first...
    np.testing.assert_allclose(obs[0, 29:32], 0.25 * terms["base_ang_vel"][0])  # ...then the scaled gyro


def test_a_zero_command_holds_the_gait_clock_and_motion_restarts_it():
    phase, standing = np.array([[0.3, 0.3 + np.pi]]), np.zeros((1, 1))
    held, standing = loco.advance_gait_clock(phase, standing, np.zeros((1, 3)))
    np.testing.assert_allclose(held, [[np.pi, np.pi]])
    assert standing[0, 0] == 1.0
    again, _ = loco.advance_gait_clock(held, standing, np.zeros((1, 3)))
    np.testing.assert_allclose(again, [[np.pi, np.pi]])
    restarted, standing = loco.advance_gait_clock(again, standing, np.array([[0.5, 0.0, 0.0]]))
    np.testing.assert_allclose(restarted, [[0.0, np.pi]])
    stepped, _ = loco.advance_gait_clock(restarted, standing, np.array([[0.5, 0.0, 0.0]]))
    np.testing.assert_allclose(stepped, [[2 * np.pi / 50, -np.pi + 2 * np.pi / 50]], atol=1e-12)


def _observed(cfg, state, ref, memory):
    """The observation hybrid_step hands the prior (captured by a fake policy)."""
    seen = {}

    def policy(obs):
        seen["obs"] = obs
        return np.zeros((len(obs), 29))

    targets, command, _ = hybrid_step(cfg, policy, state.dof_pos[None], state.dof_vel[None], state.base_quat[None],
                                      state.base_ang_vel[None], state.root_pos[None], np.ones((1, 1)),
                                      ref.root_pos[None], ref.root_quat[None], ref.dof_pos[None], memory,
                                      -np.ones(3), np.ones(3))  # fmt: skip
    return seen["obs"][0], targets[0], command[0]


def test_the_prior_sees_its_own_arm_target_not_the_measured_arms():
    cfg = HybridConfig(arm_balance=0.0)  # the gravity tilt for the arms' CoM is tested below
    arm_ref = DEFAULT_DOF_POS.copy()
    arm_ref[ARM_JOINTS] += 0.7  # the reference raises the arms
    state = _standing_state()
    ref = _window(dof=arm_ref)
    memory = initial_memory(state.base_quat[None], state.root_pos[None], ref.root_pos[None], ref.root_quat[None])
    memory[:, :29] = np.linspace(-1, 1, 29)  # the prior's last action
    obs_a, targets, _ = _observed(cfg, state, ref, memory.copy())
    moved = _standing_state(DEFAULT_DOF_POS + np.where(ARM_JOINTS, 0.4, 0.0))
    moved.dof_vel = np.where(ARM_JOINTS, 3.0, 0.0)
    obs_b, _, _ = _observed(cfg, moved, ref, memory.copy())
    np.testing.assert_allclose(obs_a, obs_b)  # measured arm position/velocity do not reach the prior
    start = sum(w for n, w, _ in loco.LOCO_OBS_TERMS[:5])
    dof_obs = obs_a[start : start + 29]
    np.testing.assert_allclose(dof_obs[ARM_JOINTS], loco.LOCO_ACTION_SCALE * memory[0, :29][ARM_JOINTS])
    vel_obs = obs_a[start + 29 : start + 58]
    assert np.all(vel_obs[ARM_JOINTS] == 0)
    np.testing.assert_allclose(targets[ARM_JOINTS], arm_ref[ARM_JOINTS])  # the arms follow the reference


def _gravity(obs):
    start = sum(w for n, w, _ in loco.LOCO_OBS_TERMS if n < "projected_gravity")
    return obs[start : start + 3]


def test_the_prior_is_told_where_the_raised_arms_put_the_com():
    """Arms measured raised in front (the prior believes them where it aimed them) put the CoM forward: the prior
    reads its gravity as if the pelvis were pitched forward by ~ arm_balance * shift / BALANCE_HEIGHT, and one
    arm raised to the left as if it rolled left."""
    from textop.control.arm_mass import arm_com
    from textop.control.hybrid import BALANCE_HEIGHT
    from textop.robot import JOINT_NAMES

    cfg = HybridConfig()
    state = _standing_state()
    ref = _window()
    memory = initial_memory(state.base_quat[None], state.root_pos[None], ref.root_pos[None], ref.root_quat[None])
    level = _gravity(_observed(cfg, state, ref, memory.copy())[0])
    np.testing.assert_allclose(level, [0.0, 0.0, -1.0], atol=1e-12)  # arms where the prior believes them
    forward = DEFAULT_DOF_POS.copy()
    for side in ("left", "right"):
        forward[JOINT_NAMES.index(f"{side}_shoulder_pitch_joint")] = -1.5
    raised = _standing_state(forward)
    g = _gravity(_observed(cfg, raised, ref, memory.copy())[0])
    shift = (arm_com(forward[None]) - arm_com(DEFAULT_DOF_POS[None]))[0]
    assert shift[0] > 0.03  # both arms held in front: the CoM moves forward by centimetres
    expected = min(cfg.arm_balance * shift[0] / BALANCE_HEIGHT, cfg.arm_balance_max)
    assert np.arcsin(g[0]) == pytest.approx(expected, rel=1e-6)  # pitched forward: +x in the pelvis frame
    assert abs(g[1]) < 1e-9
    off = _gravity(_observed(HybridConfig(arm_balance=0.0), raised, ref, memory.copy())[0])
    np.testing.assert_allclose(off, level, atol=1e-12)
    left = DEFAULT_DOF_POS.copy()
    left[JOINT_NAMES.index("left_shoulder_roll_joint")] = 1.5  # the left arm out to the side
    g = _gravity(_observed(cfg, _standing_state(left), ref, memory.copy())[0])
    assert g[1] > 0.005  # rolled to the left: gravity pulls toward +y (the left) in the pelvis frame


def test_the_command_follows_the_reference_velocity_with_a_deadband():
    cfg = HybridConfig(smooth_s=0.0)  # no low-pass: the command is the window's velocity at once
    state = _standing_state()
    still = _window(0.0)
    memory = initial_memory(state.base_quat[None], state.root_pos[None], still.root_pos[None], still.root_quat[None])
    _, _, command = _observed(cfg, state, still, memory.copy())
    np.testing.assert_allclose(command, 0.0)
    _, _, command = _observed(cfg, state, _window(0.02), memory.copy())  # below the deadband: stand
    np.testing.assert_allclose(command, 0.0)
    _, _, command = _observed(cfg, state, _window(0.5), memory.copy())
    assert command[0] == pytest.approx(0.5 * cfg.speed_gain, abs=1e-6) and abs(command[1]) < 1e-9
    _, _, command = _observed(cfg, state, _window(3.0), memory.copy())
    assert command[0] == pytest.approx(1.0)  # clipped to the prior's command range


def test_a_start_in_mid_walk_commands_the_walk_at_once():
    """A reset while the reference moves (a tracking window in mid-run) starts at the reference's velocity,
    not at zero ramping up over smooth_s, and in the robot's frame when its heading differs."""
    cfg = HybridConfig()
    state = _standing_state()
    state.base_quat = np.array([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])  # the robot faces +y
    ref = _window(0.6)
    memory = initial_memory(state.base_quat[None], state.root_pos[None], ref.root_pos[None], ref.root_quat[None])
    np.testing.assert_allclose(split_memory(memory)["velocity"][0], [0.0, 0.6, 0.0], atol=1e-9)
    _, _, command = _observed(cfg, state, ref, memory)
    assert command[0] == pytest.approx(0.6 * cfg.speed_gain, abs=1e-6) and abs(command[1]) < 1e-6


def test_hybrid_walks_with_a_walking_reference_and_stands_with_a_standing_one():
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.sim import build_model

    def run(vx: float, seconds: float = 4.0) -> np.ndarray:
        sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
        sim.start()
        ctrl = HybridController()
        ctrl.reset(sim.read_state(), _window(vx))
        for i in range(int(seconds * 50)):
            cmd = ctrl.act(sim.read_state(), _window(vx, start=i * 0.02))
            assert isinstance(cmd, JointCommand)
            sim.send(cmd)
            sim.advance(0.02)
        return sim.read_state().root_pos

    walked = run(0.4)
    assert walked[2] > 0.6 and 0.8 < walked[0] < 2.2, walked  # the reference went 1.6 m
    stood = run(0.0)
    assert stood[2] > 0.6 and np.hypot(*stood[:2]) < 0.15, stood


def test_the_runtime_controllers_import_no_torch():
    code = ("import sys; import textop.runtime.controller, textop.runtime.hybrid, textop.runtime.loco; "
            "import textop.control.hybrid, textop.control.tracker_policy, textop.control.sim_model; "
            "import textop.runtime.app, textop.motion.default_pose; "
            "from textop.runtime.controller import make_controller; "
            "make_controller('hybrid'); make_controller('tracker'); "
            "bad = [m for m in ('torch', 'tensordict', 'rsl_rl', 'textop.tracker.env') if m in sys.modules]; "
            "sys.exit(f'deploy path imported {bad}' if bad else 0)")  # fmt: skip
    subprocess.run([sys.executable, "-c", code], check=True)


def test_split_memory_covers_the_memory():
    m = split_memory(np.arange(38.0)[None])
    assert m["last_action"].shape == (1, 29) and m["frame"].shape == (1, 3)


def test_the_single_file_export_matches_the_python_controller(tmp_path):
    """Closed loop on a walking-and-turning reference with a waving arm: the exported graph (prior inside)
    gives the Python controller's joint targets to 1e-5, tick by tick, from the same states."""
    import onnx

    from textop.runtime.hybrid import ExportedHybridController
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.hybrid_export import export_hybrid
    from textop.tracker.sim import build_model

    path = export_hybrid(tmp_path / "hybrid.onnx")
    meta = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
    assert "Apache-2.0" in meta["embedded_prior_license"] and meta["joint_names"].startswith("left_hip_pitch")
    from textop.runtime.controller import make_controller, resolve_controller

    assert resolve_controller("auto", policy=path) == "hybrid"  # `--policy hybrid.onnx` runs the export
    assert isinstance(make_controller("hybrid", policy=path), ExportedHybridController)
    sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
    sim.start()
    py, ex = HybridController(), ExportedHybridController(path)

    def window(i):
        t = (i + np.arange(5)) * 0.02
        yaw = 0.4 * t
        pos = np.stack([0.4 * t, 0.05 * np.sin(3 * t), np.full(5, 0.76)], -1)
        quat = np.stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)], -1)
        dof = np.tile(DEFAULT_DOF_POS, (5, 1))
        dof[:, 22] = -1.2 + 0.5 * np.sin(6 * t)  # right shoulder pitch: a wave
        return ReferenceWindow(pos, quat, dof, np.zeros((5, 29)))

    state = sim.read_state()
    py.reset(state, window(0))
    ex.reset(state, window(0))
    worst = 0.0
    for i in range(150):
        state = sim.read_state()
        a, b = py.act(state, window(i)), ex.act(state, window(i))
        worst = max(worst, float(np.abs(a.q - b.q).max()))
        sim.send(a)
        sim.advance(0.02)
    assert worst <= 1e-5, worst
    np.testing.assert_allclose(ex.command[0], py.command, atol=1e-6)
    assert np.abs(py.command).max() > 0.1  # it walked: the comparison covered the gait, not only a stand


def test_auto_picks_the_best_ranked_controller_unless_a_policy_is_named(tmp_path, monkeypatch):
    import json

    from textop.runtime import controller as C

    ranking = tmp_path / "ranking.json"
    monkeypatch.setattr(C, "RANKING", ranking)
    assert C.resolve_controller("auto") == "tracker"  # no ranking: our own policy
    ranking.write_text(json.dumps({"controllers": {"tracker": {"score": 0.03}, "hybrid": {"score": 0.2}}}))
    assert C.resolve_controller("auto") == "hybrid"
    assert C.resolve_controller("auto", policy="some.onnx") == "tracker"
    with pytest.raises(ValueError, match="--controller"):
        C.resolve_controller("walker")


def test_the_default_run_walks_and_waves_with_the_hybrid(tmp_path):
    """The bundled generator through `textop run`'s session with the hybrid: it walks, then waves the named hand."""
    from textop.runtime.app import RunOptions, Session
    from textop.runtime.replay import command_table

    opts = RunOptions(script="stand:1, walk forward:4, wave right hand:4", realtime=False, headless=True,
                      physics="on", controller="hybrid", record=str(tmp_path / "run"))  # fmt: skip
    summary = Session(opts).run()
    assert summary["controller"] == "hybrid" and summary["safety_trips"] == []
    from textop.runtime.app import summary_text

    text = summary_text(summary)  # what `textop run` prints at the end
    assert "hybrid controller" in text and "0 fall(s)" in text and f"{summary['robot_travel_m']:.2f} m" in text
    _, walk, wave = command_table(tmp_path / "run")
    assert walk["robot_travel_m"] > 0.6 * walk["ref_travel_m"] and walk["robot_travel_m"] > 0.4
    assert summary["max_speed"] == 0.55 and walk["ref_travel_m"] <= 0.55 * 4 * 1.02  # the reference is capped
    left, right = wave["robot_wrist_z"]
    assert right > left + 0.15


def test_a_run_records_what_each_command_was_understood_as(tmp_path):
    import json

    from textop.runtime.app import RunOptions, Session

    opts = RunOptions(script="stand:0.5, raise the left hand:0.5, recite a poem about the sea:0.5", realtime=False,
                      headless=True, physics="off", record=str(tmp_path / "run"))  # fmt: skip
    session = Session(opts)
    session.run()
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text().splitlines()]
    raised = next(e for e in events if e.get("text") == "raise the left hand")
    assert raised["kind"] == "command" and raised["understood_as"] == "raise up left hand"
    refused = next(e for e in events if e["kind"] == "command_refused")
    assert "not understood" in refused["error"] and session.board.current().text == "raise the left hand"


def test_commands_are_refused_while_stopped_and_release_stands_the_robot_up(tmp_path):
    from textop.runtime.app import RunOptions, Session

    session = Session(RunOptions(script="stand:3", realtime=False, headless=True, physics="on", controller="hybrid",
                                 record=str(tmp_path / "run")))  # fmt: skip
    seen = {}

    def hook(info):
        t = info["tick"]
        if t == 25:
            session.robot.estop("test e-stop")
        elif t == 30:
            session.submit("walk", "test")  # refused: stopped
            seen["blocked"] = session.board.blocked
            session.release()
        elif t == 35:
            seen["after"] = (session.board.blocked, session.robot.tripped)
            session.submit("walk", "test")

    session.loop.hooks.append(hook)
    session.run()
    kinds = [(e["kind"], e.get("text")) for e in session.events]
    assert "e-stop" in seen["blocked"] and "Release" in seen["blocked"]
    assert ("command_refused", "walk") in kinds and ("release", None) in kinds
    assert seen["after"] == (None, None) and session.board.current().text == "walk"


def test_a_busy_machine_slows_a_real_time_run_but_never_destabilises_it():
    """Each tick takes 2x its 20 ms budget (an artificial CPU hog inside the controller): physics still steps
    4 x 5 ms per tick, so the robot stands as in a fast run and the run reports ~0.5x real time."""
    import time as _time

    from textop.runtime.app import RunOptions, Session, summary_text

    session = Session(RunOptions(script="stand:3", realtime=True, headless=True, physics="on", controller="hybrid"))
    act = session.controller.act

    def slow_act(state, ref):
        _time.sleep(0.04)
        return act(state, ref)

    session.controller.act = slow_act
    summary = session.run()
    assert summary["safety_trips"] == [] and summary["min_pelvis_height_m"] > 0.7
    assert 0.2 < summary["realtime_factor"] < 0.7
    assert "x real time" in summary_text(summary)


def _hold(cfg: HybridConfig, raised: np.ndarray, ticks: int = 150) -> list:
    """The robot's states while the hybrid holds the pose ``raised`` (from the default stand, at once)."""
    from textop.runtime.sim import MujocoBackend, MujocoConfig
    from textop.tracker.config import SimConfig
    from textop.tracker.sim import build_model

    sim = MujocoBackend(MujocoConfig(realtime=False), model=build_model(SimConfig()))
    sim.start()
    ctrl, ref = HybridController(cfg), _window(0.0, dof=raised)
    ctrl.reset(sim.read_state(), ref)
    states = []
    for _ in range(ticks):
        sim.send(ctrl.act(sim.read_state(), ref))
        sim.advance(0.02)
        states.append(sim.read_state())
    return states


def _held_wrist_error(cfg: HybridConfig, raised: np.ndarray, side: int) -> float:
    """Robot minus reference wrist height (``side`` 0 left, 1 right) after 3 s of holding the pose ``raised``."""
    from textop.robot import wrist_heights

    s, ref = _hold(cfg, raised)[-1], _window()
    robot = wrist_heights(s.root_pos[None], s.base_quat[None], s.dof_pos[None])[0, side]
    return float(robot - wrist_heights(ref.root_pos[:1], ref.root_quat[:1], raised[None])[0, side])


def test_a_held_raise_reaches_the_references_wrist_height():
    """The left arm held forward and up: the PD alone sags (the shoulder's kp is ~14 N m/rad against ~4 N m of
    gravity); with the gravity feed-forward and the lean correction the wrist is within 0.05 m of the reference's."""
    import dataclasses

    from textop.robot import JOINT_NAMES

    raised = DEFAULT_DOF_POS.copy()
    raised[JOINT_NAMES.index("left_shoulder_pitch_joint")] = -1.3
    raised[JOINT_NAMES.index("left_elbow_joint")] = 0.3
    fixed = _held_wrist_error(HybridConfig(), raised, 0)
    plain = _held_wrist_error(dataclasses.replace(HybridConfig(), arm_gravity=False, arm_lean=False), raised, 0)
    assert abs(fixed) < 0.05 and plain < -0.08, (fixed, plain)


def test_a_one_handed_raise_with_a_tilted_reference_torso_is_corrected_on_the_shoulder_roll():
    """The reference tilts its torso 0.12 rad (waist roll) with the right arm raised to the side; the prior keeps its
    waist upright, so the roll correction turns the shoulder instead and the wrist ends nearer the reference's."""
    import dataclasses

    from textop.robot import JOINT_NAMES

    raised = DEFAULT_DOF_POS.copy()
    raised[JOINT_NAMES.index("right_shoulder_pitch_joint")] = -0.8
    raised[JOINT_NAMES.index("right_shoulder_roll_joint")] = -1.1
    raised[JOINT_NAMES.index("waist_roll_joint")] = -0.12
    rolled = _held_wrist_error(HybridConfig(), raised, 1)
    upright = _held_wrist_error(dataclasses.replace(HybridConfig(), arm_roll=False), raised, 1)
    assert abs(rolled) < 0.05 and abs(upright) > abs(rolled) + 0.012, (rolled, upright)  # measured -0.044, -0.062


def test_the_waist_holds_the_upper_body_with_both_arms_overhead():
    """Both arms snapped overhead: at the G1's waist pitch kp the upper body folds forward to the joint's 30-deg stop
    under its own weight (the raised wrists then sat 0.06-0.08 m low on bench/robot.py); stiffened 1.5x it holds."""
    import dataclasses

    from textop.control.hybrid import WAIST_PITCH
    from textop.robot import JOINT_NAMES

    raised = DEFAULT_DOF_POS.copy()
    for side in ("left", "right"):
        raised[JOINT_NAMES.index(f"{side}_shoulder_pitch_joint")] = -1.9
        raised[JOINT_NAMES.index(f"{side}_elbow_joint")] = 0.2
    gains = (1.0, HybridConfig().waist_pitch_gain)
    cfg = HybridConfig(arm_balance=0.0)  # the gain alone (the prior told about the arms' CoM folds less: 25.8 deg)
    peak = {g: max(np.degrees(s.dof_pos[WAIST_PITCH])
                   for s in _hold(dataclasses.replace(cfg, waist_pitch_gain=g), raised, 250))
            for g in gains}  # fmt: skip
    assert peak[HybridConfig().waist_pitch_gain] < 20 and peak[1.0] > 28, peak  # measured 14.4, 36.7

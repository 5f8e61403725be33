"""The tracker fine-tuned from the wbt policy: the env's actor input is the deploy contract's, the warm start is the
ONNX's actor, the export runs what the Python actor computes, resume keeps the optimiser, the per-skill evaluation
picks fixed clips by label and the curves draw them."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from textop.control import wbt as W

pytestmark = pytest.mark.skipif(not W.wbt_available(), reason="holosoma-inference (the wbt policy) not installed")


def _wbt_env_config(n: int = 3, anchored: bool = False):
    from tests.tracker.conftest import exact_config

    cfg = exact_config(n)
    cfg.obs = dataclasses.replace(cfg.obs, actor="wbt", wbt_anchor=anchored)
    return cfg


def _tiny_cfg(warmup: int = 0):
    from textop.tracker.config import finetune_wbt, preset

    cfg = finetune_wbt(preset("cpu"))
    cfg.env.num_envs = 6
    cfg.env.sim.nthread = 1
    cfg.ppo.steps_per_env = 4
    cfg.ppo.critic_hidden = (32, 32)
    cfg.ppo.critic_warmup = warmup
    cfg.save_interval = 1
    cfg.keep_checkpoints = 3
    return cfg


def _window(env, i: int):
    from textop.robot.state import ReferenceWindow

    ref = env.lib.frame(env.lib.rows(env.clip[i : i + 1], env.frame[i : i + 1]))
    return ReferenceWindow(root_pos=ref["body_pos"][:, 0], root_quat=ref["body_quat"][:, 0], dof_pos=ref["dof_pos"],
                           dof_vel=ref["dof_vel"])  # fmt: skip


class Recording:
    """The ONNX policy, remembering the observations it was given."""

    def __init__(self, policy):
        self.policy, self.seen = policy, []

    def __call__(self, obs):
        self.seen.append(np.array(obs))
        return self.policy(obs)


def test_env_actor_observation_is_what_the_deploy_controller_builds(library):
    """Over several ticks (the lag and the last action carried by the memory), the training env's 154-d actor input
    equals what WbtController builds at run time from the same state and reference; a missing lag would not."""
    from textop.robot.state import RobotState
    from textop.tracker.env import TrackingEnv

    env = TrackingEnv(_wbt_env_config(), library, seed=1)
    try:
        env.reset(np.arange(3), clip=np.array([0, 0, 1]), frame=np.array([0, 40, 10]))
        obs = env.observe()
        assert obs["actor"].shape == (3, W.OBS_DIM) and obs["critic"].shape == (3, 557)
        ctrl = W.WbtController()
        ctrl.policy = rec = Recording(ctrl.policy)
        i = 1
        ctrl.reset(RobotState.from_mujoco(env.sim.qpos[i].copy(), env.sim.qvel[i].copy()), _window(env, i))
        for tick in range(4):
            state = RobotState.from_mujoco(env.sim.qpos[i].copy(), env.sim.qvel[i].copy())
            cmd = ctrl.act(state, _window(env, i))
            np.testing.assert_allclose(rec.seen[-1][0], obs["actor"][i].numpy(), atol=2e-5, rtol=1e-5)
            if tick >= 1:  # after the first tick the command block is the previous frame's reference, not this one's
                now = np.concatenate([_window(env, i).dof_pos[0], _window(env, i).dof_vel[0]])
                assert np.abs(obs["actor"][i, 90:148].numpy() - now).max() > 1e-3
            actions = torch.zeros(3, 29)
            actions[i] = torch.from_numpy(ctrl.action)
            obs, _, done, _ = env.step(actions)
            assert not done[i]
            # the env applied wbt's action rule: its targets are the controller's
            np.testing.assert_allclose(W.action_targets(env.action[i]), cmd.q, atol=1e-9)
    finally:
        env.close()


@pytest.mark.parametrize("anchored", [False, True])
def test_warm_start_actor_equals_the_onnx(library, anchored):
    """The training actor (rsl-rl's MLP + normaliser, loaded from the file) gives the ONNX's actions to 1e-5 on the
    env's own observations, and its normaliser stays frozen when the trainer updates statistics. With the anchor
    error appended (zero-initialised weights) it starts as the same policy, and the error is the planar offset of
    the reference pelvis in the robot's heading frame."""
    from textop.geometry import quat_yaw, rotate_z
    from textop.tracker.env import TrackingEnv
    from textop.tracker.train import build_ppo, update_normalizers
    from textop.tracker.wbt_export import load_into_model

    cfg = _tiny_cfg()
    cfg.env = _wbt_env_config(4, anchored)
    cfg.env.reset = dataclasses.replace(cfg.env.reset, joint_pos=0.1, vel=(0.3,) * 6)  # off-reference states
    env = TrackingEnv(cfg.env, library, seed=3)
    try:
        alg = build_ppo(env, cfg)
        load_into_model(alg.actor)
        onnx = W.WbtPolicy()
        obs = env.get_observations()
        assert obs["actor"].shape[1] == W.OBS_DIM + 2 * anchored
        seen, drift = [], 0.0
        for _ in range(5):
            with torch.no_grad():
                mine = alg.actor(obs).numpy()
            assert np.abs(mine - onnx(obs["actor"].numpy()[:, : W.OBS_DIM])).max() <= 1e-5
            if anchored:
                ref = env.lib.frame(env.lib.rows(env.clip, env.frame))["body_pos"][:, 0]
                q = env.sim.qpos
                want = rotate_z(-quat_yaw(q[:, 3:7]), ref - q[:, :3])[:, :2]
                np.testing.assert_allclose(obs["actor"].numpy()[:, W.OBS_DIM :], want, atol=1e-5)
                drift = max(drift, float(np.abs(want).max()))
            obs, _, _, _ = env.step(torch.from_numpy(mine))
            seen.append(obs)
        assert drift > 1e-3 or not anchored
        mean = alg.actor.obs_normalizer._mean.clone()
        update_normalizers(alg, seen)
        assert torch.equal(alg.actor.obs_normalizer._mean, mean)
        assert not torch.equal(alg.critic.obs_normalizer._mean, torch.zeros_like(alg.critic.obs_normalizer._mean))
    finally:
        env.close()


@pytest.mark.slow
def test_finetune_run_critic_warmup_export_and_resume(tmp_path, motion_dir):
    """A --init-from wbt run: during the critic warm-up the actor stays the ONNX's; after it the actor moves; the
    export (textop-wbt-1, with the anchor inputs) computes the Python actor through the contract and --controller
    tracker runs it, with and without a measured base position; resume continues from the saved iteration with the
    optimiser's state."""
    from textop.onnx_io import file_format
    from textop.robot.state import RobotState
    from textop.tracker.evaluate import TorchActorPolicy
    from textop.tracker.export import export_onnx
    from textop.tracker.policy import TrackerPolicy
    from textop.tracker.train import RunDir, load_policy, train
    from textop.tracker.wbt_export import build_wbt_actor

    run = tmp_path / "ft"
    train(motion_dir, run, _tiny_cfg(warmup=1), iterations=2, progress=False)
    ckpts = {int(p.stem.split("_")[1]): torch.load(p, weights_only=False) for p in RunDir(run).checkpoints()}
    shipped = build_wbt_actor().state_dict()
    w0 = ckpts[0]["actor_state_dict"]["mlp.0.weight"]
    assert torch.equal(w0[:, : W.OBS_DIM], shipped["net.0.weight"])  # warm-up: actor frozen
    assert torch.equal(w0[:, W.OBS_DIM :], torch.zeros(w0.shape[0], 2))  # the anchor error starts unread
    assert not torch.equal(ckpts[1]["actor_state_dict"]["mlp.0.weight"], w0)  # then it learns

    actor, cfg, _ = load_policy(run)
    out = export_onnx(run, tmp_path / "ft.onnx")
    assert file_format(out) == W.FORMAT
    ctrl = W.ExportedWbtController(out)
    runner = TrackerPolicy(out)  # what the runtime's --controller tracker builds
    policy = TorchActorPolicy(actor)
    from tests.tracker.conftest import moving_motion
    from textop.robot.state import window_from_motion
    from textop.tracker.env import TrackingEnv
    from textop.tracker.motion_lib import MotionLibrary

    lib = MotionLibrary([("m", moving_motion(120))])
    env = TrackingEnv(_wbt_env_config(1), lib, seed=0)
    try:
        env.reset(np.arange(1), clip=np.zeros(1, dtype=int), frame=np.array([20]))
        memory = None
        for _ in range(5):
            state = RobotState.from_mujoco(env.sim.qpos[0].copy(), env.sim.qvel[0].copy())
            win = _window(env, 0)
            args = (state.dof_pos[None], state.dof_vel[None], state.base_quat[None], state.base_ang_vel[None],
                    win.root_quat, win.dof_pos, win.dof_vel)  # fmt: skip
            shifted = dataclasses.replace(win, root_pos=win.root_pos + [0.2, -0.1, 0.0])  # a drifted robot
            anchor = W.anchor_error(state.base_quat[None], state.root_pos[None], shifted.root_pos[:1])
            if memory is None:
                memory = W.initial_memory(state.base_quat[None], state.dof_pos[None], *args[4:])
                blind = dataclasses.replace(state, root_pos=None)  # no position estimate: zero error
                zero = W.wbt_step(policy, *args, memory.copy(), anchor=np.zeros((1, 2)))[0]
                np.testing.assert_allclose(W.ExportedWbtController(out).act(blind, shifted).q, zero[0], atol=1e-5)
                assert np.abs(W.wbt_step(policy, *args, memory.copy(), anchor=anchor)[0] - zero).max() > 1e-4
            want, action, memory = W.wbt_step(policy, *args, memory, anchor=anchor)
            got = ctrl.act(state, shifted).q
            np.testing.assert_allclose(got, want[0], atol=1e-5)
            np.testing.assert_allclose(runner.step(shifted, state), want[0], atol=1e-5)
            env.step(torch.from_numpy(action))
    finally:
        env.close()
    assert window_from_motion  # the deploy-side window type is the one used above

    before = torch.load(RunDir(run).latest(), weights_only=False)
    train(motion_dir, run, resume=True, iterations=1, progress=False)
    after = torch.load(RunDir(run).latest(), weights_only=False)
    assert after["iter"] == before["iter"] + 1 == 2
    steps = lambda s: max(int(v["step"]) for v in s["optimizer_state_dict"]["state"].values())  # noqa: E731
    per_it = cfg.ppo.num_learning_epochs * cfg.ppo.num_mini_batches
    assert steps(before) == 2 * per_it and steps(after) == 3 * per_it  # the optimiser went on, not restarted
    # the frozen normaliser is still the file's after a resume
    np.testing.assert_array_equal(after["actor_state_dict"]["obs_normalizer._mean"],
                                  ckpts[0]["actor_state_dict"]["obs_normalizer._mean"])  # fmt: skip


def _fake_corpus(tmp_path):
    from helpers import synthetic_motion

    from textop.motion import save_motion

    entries = []
    for k, text in enumerate(["bow happily", "bow", "hold a horse stance", "elbow strike", "walk", "sprint forward",
                              "kick", "hop on one foot", "wave"]):  # fmt: skip
        name = f"clip{k}"
        save_motion(synthetic_motion(150 + 10 * k, seed=k), tmp_path / "clips" / f"{name}.npz")
        entries.append({"name": name, "group": "g", "text": text, "seconds": 3.0,
                        "outputs": {"clip": f"clips/{name}.npz"}})  # fmt: skip
    (tmp_path / "manifest.json").write_text(json.dumps(entries))
    return tmp_path


def test_skill_clips_are_picked_by_label_and_kept_in_the_run(tmp_path):
    from textop.tracker.skills import SkillEval, load_clips, select_clips, skill_of

    assert skill_of("elbow strike") is None and skill_of("bow sadly") == "bow"
    assert skill_of("punch from a horse stance") == "squat" and skill_of("forward jumps, turn around") == "jump"
    (tmp_path / "corpus" / "clips").mkdir(parents=True)
    corpus = _fake_corpus(tmp_path / "corpus")
    clips = select_clips(corpus, per_skill=2, window_s=2.0)
    by_skill = {}
    for skill, name, m in clips:
        by_skill.setdefault(skill, []).append(name)
        assert m.num_frames == 100  # the first 2 s
    assert by_skill == {"bow": ["bow__clip0", "bow__clip1"], "squat": ["squat__clip2"], "kick": ["kick__clip6"],
                        "jump": ["jump__clip7"], "walk": ["walk__clip4"], "run": ["run__clip5"]}  # fmt: skip
    ev = SkillEval.for_run(tmp_path / "run", corpus, every=10)
    again = SkillEval.for_run(tmp_path / "run", None, every=10)  # a resume: the saved clips, no corpus needed
    assert [n for _, n, _ in again.clips] == [n for _, n, _ in ev.clips]
    np.testing.assert_allclose(load_clips(tmp_path / "run")[0][2].dof_pos, ev.clips[0][2].dof_pos)
    assert ev.due(9) and not ev.due(10)


def test_skill_eval_rows_and_curves(tmp_path):
    """The per-skill evaluation of the shipped wbt policy fills one Succ/MPJPE pair per skill; the curves draw a
    panel pair for them."""
    from helpers import synthetic_motion

    from textop.tracker.curves import plot_curves, skill_names
    from textop.tracker.evaluate import WbtDriver
    from textop.tracker.skills import SkillEval

    clips = [("walk", "walk__a", synthetic_motion(60, seed=1, turn=0.2)),
             ("bow", "bow__b", synthetic_motion(60, seed=2, turn=0.2))]  # fmt: skip
    row = SkillEval(clips, every=1).run_driver(WbtDriver())
    keys = {"eval_succ", "eval_mpjpe", "eval_walk_succ", "eval_walk_mpjpe", "eval_bow_succ", "eval_bow_mpjpe"}
    assert keys <= set(row)
    assert all(np.isfinite(v) for v in row.values()) and row["eval_walk_mpjpe"] != row["eval_bow_mpjpe"]
    run = tmp_path / "run"
    run.mkdir()
    rows = [{"it": -1, "steps": 0, **row}, {"it": 0, "steps": 100, "reward": 0.1, "ep_len": 10.0},
            {"it": 1, "steps": 200, "reward": 0.2, "ep_len": 12.0, **row}]  # fmt: skip
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows))
    assert skill_names([rows]) == ["walk", "bow"]
    out = plot_curves(run, tmp_path / "c.png")
    assert out.stat().st_size > 10_000


def test_finetune_config_round_trip_and_checks():
    from textop.config import ConfigError
    from textop.tracker.config import EnvConfig, ObsConfig, config_from_dict

    cfg = _tiny_cfg()
    assert config_from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    assert cfg.env.obs.actor == "wbt" and cfg.ppo.actor_init == "wbt" and 0.05 <= cfg.ppo.init_std <= 0.1
    assert not cfg.env.assist.enabled and cfg.env.dr.enabled and cfg.env.sampling.mode == "adaptive"
    with pytest.raises(ConfigError):
        EnvConfig(obs=ObsConfig(actor="wbt"), base="hybrid")
    with pytest.raises(ConfigError):
        EnvConfig(obs=ObsConfig(actor="tracker-v2"))


def test_the_best_evaluation_is_read_back_from_the_runs_metrics(tmp_path):
    """The checkpoint kept as best.pt is the one with the highest Succ, less MPJPE and drift (global MPJPE), over the
    run's evaluations so far, the zero-shot baseline included; a run with none has no best yet, and rows logged
    before the drift was do not compete."""
    from textop.tracker.train import RunDir, best_eval_score, eval_score

    run = RunDir(tmp_path / "run")
    run.path.mkdir()
    assert best_eval_score(run) == -np.inf
    rows = [{"it": -1, "eval_succ": 0.167, "eval_mpjpe": 62.9, "eval_g_mpjpe": 760.0}, {"it": 0, "reward": 0.1},
            {"it": 39, "eval_succ": 0.417, "eval_mpjpe": 61.7, "eval_g_mpjpe": 950.0},
            {"it": 79, "eval_succ": 0.417, "eval_mpjpe": 60.6, "eval_g_mpjpe": 900.0},
            {"it": 119, "eval_succ": 0.417, "eval_mpjpe": 59.0, "eval_g_mpjpe": 2900.0},
            {"it": 159, "eval_succ": 0.5, "eval_mpjpe": 58.9}]  # fmt: skip
    (run.path / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    assert best_eval_score(run) == pytest.approx(eval_score(rows[3]))
    assert eval_score(rows[3]) > eval_score(rows[2]) > eval_score(rows[4]) > eval_score(rows[0])  # 2.9 m of drift
    assert eval_score(rows[5]) == -np.inf


@pytest.mark.slow
def test_anchor_lr_scale_moves_only_the_anchor_columns_faster(tmp_path, motion_dir):
    """The same first update with ppo.anchor_lr_scale 1 and 4: the anchor input's first-layer weights (zero at the
    start) move 4 times as far, every other weight the same."""
    from textop.tracker.train import RunDir, train

    weights = {}
    for scale in (1.0, 4.0):
        cfg = _tiny_cfg()
        cfg.ppo.anchor_lr_scale = scale
        train(motion_dir, tmp_path / str(scale), cfg, iterations=1, progress=False)
        last = torch.load(RunDir(tmp_path / str(scale)).latest(), weights_only=False)
        weights[scale] = last["actor_state_dict"]["mlp.0.weight"]
    one, four = weights[1.0], weights[4.0]
    assert one[:, W.OBS_DIM :].abs().max() > 0  # the update reached the anchor columns
    torch.testing.assert_close(four[:, W.OBS_DIM :], 4.0 * one[:, W.OBS_DIM :])
    torch.testing.assert_close(four[:, : W.OBS_DIM], one[:, : W.OBS_DIM])

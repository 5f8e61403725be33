"""The residual tracker on the hybrid controller: zero at start, its base exactly the hybrid, critic warm-up."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import torch

from tests.tracker.conftest import exact_config


def _env(library, base: str):
    from textop.tracker.env import TrackingEnv

    cfg = dataclasses.replace(exact_config(2), base=base)
    env = TrackingEnv(cfg, library, seed=3)
    env.auto_reset = False
    env.reset(np.arange(2), clip=np.array([0, 1]), frame=np.array([0, 5]))
    env.observe()
    return env


def test_numpy_prior_matches_its_onnx_file():
    from textop.runtime.loco import LOCO_OBS_DIM, LocoPolicy
    from textop.tracker.residual import PriorMLP

    obs = np.random.default_rng(0).normal(size=(6, LOCO_OBS_DIM)) * 0.5
    np.testing.assert_allclose(PriorMLP("ppo")(obs), LocoPolicy("ppo")(obs), atol=1e-4)


def test_zero_residual_is_the_hybrid_controller(library):
    from textop.tracker.evaluate import HybridDriver

    residual, plain = _env(library, "hybrid"), _env(library, "none")
    try:
        driver = HybridDriver()
        driver.reset(plain)
        for _ in range(40):
            residual.step(torch.zeros(2, 29))
            driver.step(plain, None)
        np.testing.assert_allclose(residual.sim.qpos, plain.sim.qpos, atol=1e-9)
        assert np.abs(residual.sim.qpos[:, 7:] - residual.default_pos).max() > 0.02  # it really moved
        # A non-zero residual moves the targets by residual_scale * ACTION_SCALE * action.
        before = residual.sim.qpos.copy()
        residual.step(torch.ones(2, 29))
        assert not np.allclose(residual.sim.qpos, before)
    finally:
        residual.close()
        plain.close()


def test_bootstrap_run_starts_at_zero_and_warms_up_the_critic(tmp_path, motion_dir):
    from textop.tracker.config import bootstrap_residual, preset
    from textop.tracker.train import RunDir, train

    cfg = bootstrap_residual(preset("cpu"))
    assert cfg.env.base == "hybrid" and not cfg.env.assist.enabled
    cfg.env.num_envs, cfg.env.sim.nthread, cfg.ppo.steps_per_env = 4, 1, 4
    cfg.ppo.actor_hidden = cfg.ppo.critic_hidden = (16, 16)
    cfg.ppo.critic_warmup = 2
    from textop.tracker.train import PeriodicEval

    out = tmp_path / "r"
    train(motion_dir, out, cfg, iterations=2, progress=False, evaluator=PeriodicEval([motion_dir], every=2))
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert "eval_succ" not in rows[0] and 0.0 <= rows[1]["eval_succ"] <= 1.0 and rows[1]["eval_mpjpe"] > 0
    assert (out / "checkpoints" / "best.pt").is_file()  # its rows compete for best.pt like the skill evaluation's
    state = torch.load(RunDir(out).latest(), weights_only=False)
    actor, critic = state["actor_state_dict"], state["critic_state_dict"]
    assert torch.count_nonzero(actor["mlp.4.weight"]) == 0 and torch.count_nonzero(actor["mlp.4.bias"]) == 0
    train(motion_dir, out, resume=True, iterations=1, progress=False)  # past the warm-up the actor learns
    after = torch.load(RunDir(out).latest(), weights_only=False)
    assert torch.count_nonzero(after["actor_state_dict"]["mlp.4.weight"]) > 0
    assert not torch.equal(after["critic_state_dict"]["mlp.0.weight"], critic["mlp.0.weight"])


def test_the_export_is_the_hybrid_plus_the_residual(tmp_path, motion_dir):
    """One ONNX file: the hybrid controller (prior inside) + residual_scale * ACTION_SCALE * actor(obs); runs as
    `--controller tracker` and in `textop track eval`."""
    from tests.tracker.conftest import moving_motion
    from textop.robot import ACTION_SCALE
    from textop.robot.state import RobotState, window_from_motion
    from textop.runtime.controller import make_controller
    from textop.runtime.hybrid import ExportedResidualController, HybridController
    from textop.tracker.config import bootstrap_residual, preset
    from textop.tracker.evaluate import evaluate
    from textop.tracker.export import export_onnx
    from textop.tracker.train import RunDir, train

    cfg = bootstrap_residual(preset("cpu"))
    cfg.env.num_envs, cfg.env.sim.nthread, cfg.ppo.steps_per_env = 4, 1, 4
    cfg.ppo.actor_hidden = cfg.ppo.critic_hidden = (16, 16)
    run = tmp_path / "r"
    train(motion_dir, run, cfg, iterations=1, progress=False)
    ckpt = RunDir(run).latest()
    state = torch.load(ckpt, weights_only=False)
    bias = torch.linspace(-1.0, 1.0, 29)
    state["actor_state_dict"]["mlp.4.bias"] = bias  # output weights are zero: the residual is this constant
    torch.save(state, ckpt)
    path = export_onnx(run, tmp_path / "residual.onnx")
    ctrl = make_controller("tracker", policy=path)
    assert isinstance(ctrl, ExportedResidualController)
    hybrid = HybridController()
    m = moving_motion()
    robot = RobotState.from_mujoco(np.concatenate([m.root_pos[0], m.root_quat[0], m.dof_pos[0]]), np.zeros(35))
    for t in range(5):
        ref = window_from_motion(m, t, ctrl.window)
        got, want = ctrl.act(robot, ref).q, hybrid.act(robot, ref).q
        np.testing.assert_allclose(got - want, cfg.env.residual_scale * ACTION_SCALE * bias.numpy(), atol=1e-5)
    report = evaluate(str(path), [str(motion_dir)])
    assert report["overall"]["clips"] == 2 and report["policy"].endswith("residual.onnx")
    hybrid_report = evaluate(None, [str(motion_dir)], controller="hybrid")  # the same clips, the hybrid alone
    assert hybrid_report["overall"]["clips"] == 2 and hybrid_report["policy"] == ""


def test_a_prior_that_is_not_a_plain_mlp_runs_through_its_onnx_file(library):
    from textop.runtime.hybrid import HybridConfig
    from textop.runtime.loco import LocoPolicy
    from textop.tracker.residual import HybridBase, PriorMLP

    env = _env(library, "none")
    try:
        base = HybridBase(2, HybridConfig(prior="fastsac"))
        assert isinstance(base.prior, LocoPolicy) and isinstance(HybridBase(2).prior, PriorMLP)
        base.reset(env, np.arange(2))
        assert base.targets(env).shape == (2, 29)
    finally:
        env.close()


def test_a_residual_run_records_its_hybrid_config_and_the_export_rebuilds_that_one(tmp_path, motion_dir):
    """The base a residual run trains on is part of its config.json; the export embeds that base, not a default."""
    from textop.onnx_io import metadata, session
    from textop.tracker.config import bootstrap_residual, preset
    from textop.tracker.export import export_onnx
    from textop.tracker.train import RunDir, train

    cfg = bootstrap_residual(preset("cpu"))
    cfg.env.num_envs, cfg.env.sim.nthread, cfg.ppo.steps_per_env = 4, 1, 4
    cfg.ppo.actor_hidden = cfg.ppo.critic_hidden = (16, 16)
    cfg.env.hybrid.speed_gain, cfg.env.hybrid.arm_lead = 1.1, 2  # not the defaults (1.3, 1)
    run = tmp_path / "r"
    train(motion_dir, run, cfg, iterations=1, progress=False)
    saved = json.loads((run / "config.json").read_text())["env"]["hybrid"]
    assert saved["speed_gain"] == 1.1 and saved["arm_lead"] == 2
    assert RunDir(run).config().env.hybrid == cfg.env.hybrid
    path = export_onnx(run, tmp_path / "residual.onnx")
    embedded = json.loads(metadata(session(path))["hybrid_config"])
    assert embedded == dataclasses.asdict(cfg.env.hybrid)

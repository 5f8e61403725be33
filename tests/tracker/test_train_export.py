"""PPO training loop (checkpoint + resume), ONNX export parity and metadata, ONNX evaluation."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from textop.robot import JOINT_NAMES
from textop.tracker.config import config_from_dict, preset


def _tiny_cfg():
    cfg = preset("cpu")
    cfg.env.num_envs = 8
    cfg.env.sim.nthread = 1
    cfg.ppo.steps_per_env = 4
    cfg.ppo.actor_hidden = cfg.ppo.critic_hidden = (32, 32)
    cfg.save_interval = 1
    cfg.keep_checkpoints = 2
    return cfg


def test_config_round_trip():
    for name in ("cpu", "paper"):
        cfg = preset(name)
        assert config_from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    assert preset("paper").env.num_envs == 8192 and preset("paper").ppo.actor_hidden == (2048, 1024, 512)
    with pytest.raises(ValueError):
        preset("gpu-farm")


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, motion_dir):
    from textop.tracker.train import train

    out = tmp_path_factory.mktemp("run") / "r"
    train(motion_dir, out, _tiny_cfg(), iterations=2, progress=False)
    return out


def test_checkpoint_and_resume(tiny_run, motion_dir):
    from textop.tracker.train import RunDir, train

    with pytest.raises(FileExistsError):
        train(motion_dir, tiny_run, _tiny_cfg(), iterations=1, progress=False)
    run = RunDir(tiny_run)
    first = torch.load(run.latest(), weights_only=False)
    assert first["iter"] == 1 and first["stats"]["steps"] == 2 * 8 * 4
    assert {"actor_state_dict", "critic_state_dict", "optimizer_state_dict", "sampler", "rng"} <= set(first)
    train(motion_dir, tiny_run, resume=True, iterations=1, progress=False)
    second = torch.load(run.latest(), weights_only=False)
    assert second["iter"] == 2 and second["stats"]["steps"] == 3 * 8 * 4
    assert len(run.checkpoints()) == 2  # keep_checkpoints
    rows = [json.loads(line) for line in (tiny_run / "metrics.jsonl").read_text().splitlines()]
    assert [r["it"] for r in rows] == [0, 1, 2]
    # The actor's normaliser learnt the observation statistics.
    assert not torch.allclose(second["actor_state_dict"]["obs_normalizer._mean"], torch.tensor(0.0))


def test_init_starts_a_new_run_from_another_runs_weights(tiny_run, tmp_path, motion_dir):
    from textop.tracker.train import RunDir, train

    src = RunDir(tiny_run).latest()
    out = train(motion_dir, tmp_path / "ft", _tiny_cfg(), iterations=1, progress=False, init=src)
    new, old = torch.load(out, weights_only=False), torch.load(src, weights_only=False)
    assert new["iter"] == 0 and new["stats"]["steps"] == 8 * 4  # its own counters
    other_seed = _tiny_cfg()
    other_seed.seed = 1
    fresh = torch.load(train(motion_dir, tmp_path / "fresh", other_seed, iterations=1, progress=False),
                       weights_only=False)  # fmt: skip
    w = next(k for k in old["actor_state_dict"] if k.endswith("weight"))
    moved = (new["actor_state_dict"][w] - old["actor_state_dict"][w]).abs().max()
    assert moved < 0.5 * (fresh["actor_state_dict"][w] - old["actor_state_dict"][w]).abs().max()


def test_init_reestimates_observation_statistics_on_the_new_motions(tmp_path, motion_dir):
    """A stand-only source run has ~0 std on the reference dims; fine-tuned on moving clips, the
    statistics must come from those clips, not scale their reference by 1/eps."""
    from textop.generator.stream import default_pose_motion
    from textop.motion import save_motion
    from textop.tracker.train import train

    still = tmp_path / "still"
    still.mkdir()
    save_motion(default_pose_motion(200), still / "stand.npz")
    src = train(still, tmp_path / "stand", _tiny_cfg(), iterations=1, progress=False)
    out = train(motion_dir, tmp_path / "ft", _tiny_cfg(), iterations=1, progress=False, init=src)
    ref_dims = slice(0, 29)  # first future frame's reference joint positions
    old = torch.load(src, weights_only=False)["actor_state_dict"]
    new = torch.load(out, weights_only=False)["actor_state_dict"]
    assert old["obs_normalizer._std"][0, ref_dims].max() < 1e-3 < new["obs_normalizer._std"][0, ref_dims].max()
    # the rest keeps the source's statistics and their weight (count), plus this run's one update
    assert int(new["obs_normalizer.count"]) == int(old["obs_normalizer.count"]) + 8 * 4
    # inputs the source never saw vary start with no effect: zero first-layer weights, then one update
    # (20 Adam steps of lr 3e-4 move a weight by at most ~0.006)
    fresh = (old["obs_normalizer._std"][0] < 1e-3) & (new["obs_normalizer._std"][0] >= 1e-3)
    assert fresh.any()
    assert new["mlp.0.weight"][:, fresh].abs().max() < 0.01 < old["mlp.0.weight"][:, fresh].abs().max()


def test_onnx_export_parity_and_metadata(tiny_run, tmp_path):
    import onnxruntime as ort
    from tensordict import TensorDict

    from textop.tracker.export import export_onnx, read_metadata
    from textop.tracker.train import load_policy

    actor, cfg, _ = load_policy(tiny_run)
    out = export_onnx(tiny_run, tmp_path / "policy.onnx")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.onnx"]  # no external .data file
    # Inputs from the observation distribution the normaliser has seen (normalised ~ N(0, 1)).
    norm = actor.obs_normalizer
    x = norm._mean + norm._std * torch.randn(64, 431)
    with torch.no_grad():
        ref = actor(TensorDict({"actor": x}, batch_size=[64])).numpy()
    got = ort.InferenceSession(str(out)).run(None, {"obs": x.numpy()})[0]
    assert np.abs(got - ref).max() <= 1e-5
    meta = read_metadata(out)
    assert tuple(meta["joint_names"].split(",")) == JOINT_NAMES
    assert len(meta["joint_stiffness"].split(",")) == 29 and meta["observation_dim"] == "431"
    assert sum(map(int, meta["observation_dims"].split(","))) == 431
    assert meta["anchor_body_name"] == "pelvis" and len(meta["body_names"].split(",")) == 14
    assert meta["precision"] == "fp32"
    q = export_onnx(tiny_run, tmp_path / "int8" / "policy.onnx", int8=True)
    assert sorted(p.name for p in q.parent.iterdir()) == ["policy.onnx"]
    assert read_metadata(q)["precision"] == "int8" and read_metadata(q)["joint_names"] == meta["joint_names"]
    assert float(read_metadata(q)["int8_relative_error"]) < 0.5 and "reduce_range" in read_metadata(q)["int8_scheme"]
    got8 = ort.InferenceSession(str(q)).run(None, {"obs": x.numpy()})[0]
    assert np.abs(got8 - ref).max() < 0.05 * max(1.0, np.abs(ref).max())


def test_eval_runs_onnx_policy(tiny_run, tmp_path, motion_dir):
    from textop.tracker.evaluate import evaluate
    from textop.tracker.export import export_onnx

    policy = export_onnx(tiny_run, tmp_path / "p.onnx")
    rep = evaluate(policy, [motion_dir / "short.npz"], dr=False, stand_s=1.0)
    assert set(rep["per_clip"]) == {"short", "stand_1s"}
    o = rep["overall"]
    assert o["clips"] == 2 and 0.0 <= o["succ"] <= 1.0
    for clip in rep["per_clip"].values():
        assert clip["frames"] >= 1 and clip["g_mpjpe"] >= 0.0
        assert clip["fell"] or clip["frames"] == (60 if clip is rep["per_clip"]["short"] else 51)
    with pytest.raises(FileNotFoundError):
        evaluate(tmp_path / "missing.onnx", [motion_dir])


def test_bundle_writes_policy_curves_and_card(tiny_run, tmp_path, motion_dir):
    from textop.cli.main import main
    from textop.tracker.evaluate import OnnxPolicy

    report = tmp_path / "walk_dr_on.json"
    assert main(["track", "eval", "--policy", str(_export(tiny_run, tmp_path)), "--motions", str(motion_dir),
                 "--dr", "on", "--out", str(report)]) == 0  # fmt: skip
    out = tmp_path / "bundle"
    assert main(["track", "bundle", str(tiny_run), "--out", str(out), "--eval", str(report),
                 "--data-note", "synthetic test clips"]) == 0  # fmt: skip
    assert OnnxPolicy(out / "policy.onnx").obs_dim == 431
    assert (out / "curves.png").stat().st_size > 0
    card = (out / "MODEL_CARD.md").read_text()
    assert "synthetic test clips" in card and "walk_dr_on (DR on)" in card and "samples" in card
    assert main(["track", "bundle", str(tmp_path / "no-run"), "--out", str(out)]) == 1


def _export(run, tmp_path):
    from textop.tracker.export import export_onnx

    return export_onnx(run, tmp_path / "p.onnx")


def test_filter_preset_and_privileged_export(tmp_path, motion_dir):
    """The filtering tracker: privileged 557-d actor, relaxed terminations; filter writes its tables."""
    import csv

    from textop.tracker.export import export_onnx, read_metadata
    from textop.tracker.filter import filter_motions
    from textop.tracker.train import train

    cfg = preset("filter")
    assert cfg.env.obs.privileged_actor and not cfg.env.dr.enabled
    assert not cfg.env.terminations.ee_height and not cfg.env.terminations.pelvis_height
    tiny = _tiny_cfg()
    cfg.env.num_envs, cfg.env.sim.nthread, cfg.ppo = 8, 1, tiny.ppo
    train(motion_dir, tmp_path / "run", cfg, iterations=1, progress=False)
    policy = export_onnx(tmp_path / "run", tmp_path / "f.onnx")
    assert read_metadata(policy)["observation_dim"] == "557"
    rep = filter_motions(policy, motion_dir, tmp_path / "out", stride_s=0.6)
    assert rep["motions"] == 2 and rep["kept"] + rep["dropped"] == 2
    kept = (tmp_path / "out" / "kept.txt").read_text().splitlines()
    with open(tmp_path / "out" / "dropped.csv") as f:
        dropped = list(csv.DictReader(f))
    assert len(kept) == rep["kept"] and len(dropped) == rep["dropped"]
    assert all(r["reason"] for r in dropped)
    assert set(rep["failure_rate"]) == {"moving", "short"}


def test_sigterm_checkpoints_and_stops(tmp_path, motion_dir):
    """A kill (SIGTERM) mid-run finishes the iteration, saves it, and returns; resume continues from it."""
    import os
    import signal
    import threading

    from textop.tracker.train import RunDir, train

    cfg = _tiny_cfg()
    cfg.save_interval = 1000  # only the signal makes a checkpoint
    timer = threading.Timer(3.0, lambda: os.kill(os.getpid(), signal.SIGTERM))
    timer.start()
    try:
        last = train(motion_dir, tmp_path / "r", cfg, iterations=10_000, progress=False)
    finally:
        timer.cancel()
    it = torch.load(last, weights_only=False)["iter"]
    assert 0 <= it < 9_999 and RunDir(tmp_path / "r").latest() == last
    train(motion_dir, tmp_path / "r", resume=True, iterations=1, progress=False)
    assert torch.load(RunDir(tmp_path / "r").latest(), weights_only=False)["iter"] == it + 1


def test_runner_observation_matches_env_and_step(tiny_run, tmp_path, exact_env, motion_dir):
    """The deploy-side runner builds exactly the env's actor observation from raw robot state."""
    from textop.motion import load_motion
    from textop.tracker.export import export_onnx
    from textop.tracker.policy import RobotState, TrackerPolicy, window_from_motion

    env = exact_env  # env 1 is on clip 0 ("moving") at frame 40
    motion = load_motion(motion_dir / "moving.npz")
    policy = TrackerPolicy(export_onnx(tiny_run, tmp_path / "p.onnx"))
    for _ in range(2):
        i = 1
        ref = window_from_motion(motion, int(env.frame[i]), policy.future_steps)
        robot = RobotState.from_mujoco(env.sim.qpos[i].copy(), env.sim.qvel[i].copy())
        policy.last_action = env.last_action[i].copy()
        np.testing.assert_allclose(policy.observation(ref, robot), env.get_observations()["actor"][i].numpy(),
                                   rtol=1e-5, atol=1e-5)  # fmt: skip
        targets = policy.step(ref, robot)
        assert targets.shape == (29,) and np.all(np.isfinite(targets))
        actions = torch.zeros(3, 29)
        actions[i] = torch.from_numpy(policy.last_action)
        env.step(actions)
    with pytest.raises(ValueError):
        policy.observation(window_from_motion(motion, 0, 3), robot)


def _rank_main(rank: int, world: int, port: int, motion_dir, out) -> None:
    import os

    os.environ.update(WORLD_SIZE=str(world), RANK=str(rank), LOCAL_RANK=str(rank), MASTER_ADDR="127.0.0.1",
                      MASTER_PORT=str(port))  # fmt: skip
    from textop.tracker.train import train

    train(motion_dir, out, _tiny_cfg(), iterations=2, progress=False)
    torch.distributed.destroy_process_group()


def test_multi_process_training_gloo(tmp_path, motion_dir):
    """The torchrun path (2 ranks, gloo on CPU): one checkpoint, samples of both ranks counted."""
    import socket

    import torch.multiprocessing as mp

    from textop.tracker.train import RunDir

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    mp.spawn(_rank_main, args=(2, port, motion_dir, tmp_path / "r"), nprocs=2, join=True)
    state = torch.load(RunDir(tmp_path / "r").latest(), weights_only=False)
    assert state["iter"] == 1 and state["stats"]["steps"] == 2 * 2 * 8 * 4


@pytest.mark.parametrize("body", [0.0, 1.0])
def test_feedforward_in_env_and_exported_graph(motion_dir, make_env, tmp_path, body):
    """With env.arm_feedforward (and env.body_feedforward) the policy outputs a residual: a zero action puts
    those targets on the reference, and the exported ONNX adds the same term so the deploy side sees a
    full action."""
    import onnxruntime as ort
    from tensordict import TensorDict

    from textop.robot import ACTION_SCALE, ARM_JOINTS, DEFAULT_DOF_POS
    from textop.tracker.env import feedforward_action
    from textop.tracker.export import export_onnx, read_metadata
    from textop.tracker.train import load_policy, train

    env = make_env(arm_feedforward=1.0, body_feedforward=body)
    ref_q = env.lib.dof_pos[env.lib.rows(env.clip, env.frame)].astype(np.float64)
    env.step(torch.zeros(3, 29))
    targets = DEFAULT_DOF_POS + ACTION_SCALE * env.action
    np.testing.assert_allclose(targets[:, ARM_JOINTS], ref_q[:, ARM_JOINTS], atol=1e-9)
    other = ref_q[:, ~ARM_JOINTS] if body else np.tile(DEFAULT_DOF_POS[~ARM_JOINTS], (3, 1))
    np.testing.assert_allclose(targets[:, ~ARM_JOINTS], other, atol=1e-9)
    assert np.abs(ref_q - DEFAULT_DOF_POS).max(0)[ARM_JOINTS].max() > 0.05  # the clip moves an arm
    assert np.abs(ref_q - DEFAULT_DOF_POS).max(0)[~ARM_JOINTS].max() > 0.05  # and a leg

    cfg = _tiny_cfg()
    cfg.env.arm_feedforward, cfg.env.body_feedforward = 1.0, body
    train(motion_dir, tmp_path / "r", cfg, iterations=1, progress=False)
    actor, _, _ = load_policy(tmp_path / "r")
    out = export_onnx(tmp_path / "r", tmp_path / "p.onnx")
    meta = read_metadata(out)
    assert meta["arm_feedforward"] == "1" and float(meta["body_feedforward"]) == body
    x = actor.obs_normalizer._mean + actor.obs_normalizer._std * torch.randn(16, 431)
    with torch.no_grad():
        residual = actor(TensorDict({"actor": x}, batch_size=[16])).numpy()
    got = ort.InferenceSession(str(out)).run(None, {"obs": x.numpy()})[0]
    ff = feedforward_action(x[:, :29].numpy().astype(np.float64), 1.0, body)
    np.testing.assert_allclose(got, residual + ff, atol=1e-4)

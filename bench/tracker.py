"""Tracker benchmarks: env throughput vs the raw mj_step limit (same states, same run), policy latency.

    .venv/bin/python bench/tracker.py [--envs 192] [--steps 50] [--threads 2]

Prints policy steps/s of (1) plain mj_step over the same env states on one thread and that x the
thread count (the physics limit), (2) BatchSim alone (mujoco.rollout + kinematics), (3) the full
TrackingEnv step with every observation/reward/termination/DR term on; then single-sample policy
latency of torch vs ONNX Runtime for the cpu and paper network sizes; and whole PPO iterations (rollout +
update) as samples/h, from scratch and fine-tuning from wbt.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
import torch


def _lib():
    from pathlib import Path

    from textop.tracker.motion_lib import MotionLibrary

    runs = Path(__file__).resolve().parents[1] / "runs" / "tracker_motions"
    if runs.is_dir() and any(runs.glob("*.npz")):
        return MotionLibrary.from_paths(sorted(runs.glob("walk*.npz"))[:2] or sorted(runs.glob("*.npz"))[:2])
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "tracker"))
    from conftest import moving_motion

    return MotionLibrary([("synthetic", moving_motion(500))])


def bench_env(num_envs: int, steps: int, threads: int) -> None:
    from textop.tracker.config import preset
    from textop.tracker.env import TrackingEnv
    from textop.tracker.sim import STATE_SPEC

    cfg = preset("cpu").env
    cfg.num_envs = num_envs
    cfg.sim.nthread = threads
    env = TrackingEnv(cfg, _lib(), seed=0)
    actions = torch.zeros(num_envs, 29)
    for _ in range(5):
        env.step(actions)
    # All three on the SAME states every step: raw mj_step and BatchSim from a snapshot (restored
    # afterwards), then the full env step that advances the episode.
    m = env.sim.base_model
    d = mujoco.MjData(m)
    t_raw = t_sim = t_env = 0.0
    n_raw = 0
    for k in range(steps):
        if k % 25 == 0:  # fresh episodes now and then: training-like states, not robots lying on the floor
            env.reset(np.arange(num_envs))
            env.observe()
        snap, sens = env.sim.state.copy(), env.sim.sensordata.copy()
        target = env.default_pos.copy()
        if k % 5 == 0:  # raw single-thread mj_step, timed around mj_step only
            for i in range(num_envs):
                mujoco.mj_setState(m, d, snap[i], STATE_SPEC)
                d.ctrl[:] = target[i]
                t = time.perf_counter()
                mujoco.mj_step(m, d, nstep=cfg.sim.decimation)
                t_raw += time.perf_counter() - t
            n_raw += num_envs
        t = time.perf_counter()
        env.sim.step(target)
        t_sim += time.perf_counter() - t
        env.sim.state[:], env.sim.sensordata[:] = snap, sens
        env.sim.update_kinematics()
        t = time.perf_counter()
        env.step(actions)
        t_env += time.perf_counter() - t
    raw1 = n_raw / t_raw
    sim_rate = num_envs * steps / t_sim
    env_rate = num_envs * steps / t_env
    env.close()
    limit = raw1 * threads
    print(f"envs {num_envs}, {threads} thread(s), {cfg.sim.decimation} substeps of {cfg.sim.sim_dt * 1e3:g} ms")
    us = 1e6 / raw1 / cfg.sim.decimation
    print(f"  raw mj_step, 1 thread        {raw1:8.0f} policy steps/s  ({us:.1f} us/substep)")
    print(f"  raw limit x{threads} threads         {limit:8.0f} policy steps/s")
    print(f"  BatchSim (rollout+kinematics) {sim_rate:8.0f} policy steps/s  = {sim_rate / limit:5.1%} of limit")
    print(f"  TrackingEnv, all terms on     {env_rate:8.0f} policy steps/s  = {env_rate / limit:5.1%} of limit")


def _ort_ms(path: str, x: np.ndarray, threads: int, reps: int) -> tuple[float, np.ndarray]:
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    sess = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
    feed = {"obs": x}
    for _ in range(50):
        out = sess.run(None, feed)[0]
    t0 = time.perf_counter()
    for _ in range(reps):
        sess.run(None, feed)
    return (time.perf_counter() - t0) / reps, out


def bench_policy(reps: int = 2000) -> None:
    import os
    import tempfile

    from onnxruntime.quantization import QuantType, quantize_dynamic

    from textop.tracker.config import preset

    for name in ("cpu", "paper"):
        hidden = preset(name).ppo.actor_hidden
        layers, d = [], 431
        for h in hidden:
            layers += [torch.nn.Linear(d, h), torch.nn.ELU()]
            d = h
        net = torch.nn.Sequential(*layers, torch.nn.Linear(d, 29)).eval()
        x = torch.randn(1, 431)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "p.onnx")
            torch.onnx.export(net, (x,), path, input_names=["obs"], output_names=["actions"], dynamo=False)
            path8 = os.path.join(tmp, "p8.onnx")
            quantize_dynamic(path, path8, weight_type=QuantType.QInt8)
            for threads in (1, 2):
                torch.set_num_threads(threads)
                with torch.inference_mode():
                    for _ in range(50):
                        net(x)
                    t0 = time.perf_counter()
                    for _ in range(reps):
                        net(x)
                    t_torch = (time.perf_counter() - t0) / reps
                t_ort, out = _ort_ms(path, x.numpy(), threads, reps)
                t_int8, out8 = _ort_ms(path8, x.numpy(), threads, reps)
                err = float(np.abs(out8 - out).max())
                print(f"  policy {name:5s} {hidden}, {threads} thread(s): torch {t_torch * 1e3:.3f} ms, "
                      f"ONNX Runtime {t_ort * 1e3:.3f} ms, int8 {t_int8 * 1e3:.3f} ms per step "
                      f"(int8 max |action err| {err:.4f})")  # fmt: skip


def bench_ppo(num_envs: int, iterations: int, threads: int) -> None:
    """Samples/h of whole PPO iterations (rollout + update, both cores: physics threads and torch threads), from
    scratch (cpu preset) and fine-tuning from wbt (its 154-d observation by the contract, frozen actor normaliser),
    on the same motions; the first iteration (warm-up, allocation) is not counted."""
    import json
    import os
    import tempfile

    from textop.tracker.config import finetune_wbt, preset
    from textop.tracker.train import train

    lib = _lib()
    with tempfile.TemporaryDirectory() as tmp:
        from textop.motion import Motion, save_motion

        os.makedirs(f"{tmp}/motions")
        for c in lib.clips:  # the bench motions as files, what train() reads
            rows = slice(c.start, c.start + c.length)
            save_motion(Motion(fps=lib.fps, root_pos=lib.body_pos[rows, 0].astype(float),
                               root_quat=lib.body_quat[rows, 0].astype(float),
                               dof_pos=lib.dof_pos[rows].astype(float)), f"{tmp}/motions/{c.name}.npz")  # fmt: skip
        for name, make in (("scratch (cpu preset)", lambda: preset("cpu")),
                           ("fine-tune from wbt", lambda: finetune_wbt(preset("cpu")))):  # fmt: skip
            cfg = make()
            cfg.env.num_envs, cfg.env.sim.nthread, cfg.torch_threads = num_envs, threads, threads
            cfg.env.assist.enabled = False
            cfg.ppo.critic_warmup = 0
            out = f"{tmp}/run_{len(name)}"
            train(f"{tmp}/motions", out, cfg, iterations=iterations + 1, progress=False)
            rows = [json.loads(line) for line in open(f"{out}/metrics.jsonl")][1:]
            steps, wall = sum(cfg.ppo.steps_per_env * num_envs for _ in rows), sum(r["collect_s"] + r["learn_s"]
                                                                                     for r in rows)  # fmt: skip
            learn = sum(r["learn_s"] for r in rows) / wall
            print(f"  PPO {name:22s} {num_envs} envs x {cfg.ppo.steps_per_env} steps, {threads} threads: "
                  f"{steps / wall * 3600:10.3g} samples/h with updates ({learn:.0%} of the time in the update)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=192)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--skip-env", action="store_true")
    ap.add_argument("--skip-policy", action="store_true")
    ap.add_argument("--skip-ppo", action="store_true")
    ap.add_argument("--ppo-iterations", type=int, default=4, help="PPO iterations timed per row")
    args = ap.parse_args()
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    torch.set_num_threads(1)
    if not args.skip_env:
        bench_env(args.envs, args.steps, args.threads)
    if not args.skip_ppo:
        print("PPO training throughput:")
        bench_ppo(args.envs, args.ppo_iterations, args.threads)
    if not args.skip_policy:
        print("policy latency (batch 1):")
        bench_policy()
        from runtime import controller_latency, stats  # bench/runtime.py, beside this file

        print("controller step in the runtime (act: observation + ONNX + targets):")
        for name, ms in controller_latency().items():
            print(f"  {name:8s} {stats(ms)}")


if __name__ == "__main__":
    main()

"""PPO training of the tracker with rsl-rl-lib's PPO and MLP models (asymmetric actor-critic).

Our own loop around ``rsl_rl.algorithms.PPO`` (not its OnPolicyRunner) so that checkpoints carry
everything needed to resume after a kill — models, optimizer, normalisers, adaptive-sampler state
and every RNG — and so that progress, TensorBoard and a metrics.jsonl curve come from one place.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import pickle
import time
from collections import deque
from pathlib import Path

import numpy as np
import torch

from textop.motion.motion import atomic_write
from textop.tracker.config import TrackerConfig, config_from_dict
from textop.tracker.env import TrackingEnv
from textop.tracker.motion_lib import MotionLibrary

log = logging.getLogger(__name__)


def rsl_cfg(cfg: TrackerConfig) -> dict:
    p = cfg.ppo
    return {
        "num_steps_per_env": p.steps_per_env,
        "obs_groups": {"actor": ["actor"], "critic": ["critic"]},
        "multi_gpu": None,
        "algorithm": {
            "class_name": "rsl_rl.algorithms:PPO", "num_learning_epochs": p.num_learning_epochs,
            "num_mini_batches": p.num_mini_batches, "clip_param": p.clip_param, "gamma": p.gamma, "lam": p.lam,
            "value_loss_coef": p.value_loss_coef, "entropy_coef": p.entropy_coef, "learning_rate": p.learning_rate,
            "max_grad_norm": p.max_grad_norm, "use_clipped_value_loss": True, "schedule": p.schedule,
            "desired_kl": p.desired_kl, "rnd_cfg": None, "symmetry_cfg": None,
        },
        "actor": {
            "class_name": "rsl_rl.models:MLPModel", "hidden_dims": list(p.actor_hidden), "activation": p.activation,
            "obs_normalization": True,
            "distribution_cfg": {"class_name": "rsl_rl.modules.distribution:GaussianDistribution",
                                 "init_std": p.init_std, "std_type": "scalar"},
        },
        "critic": {"class_name": "rsl_rl.models:MLPModel", "hidden_dims": list(p.critic_hidden),
                   "activation": p.activation, "obs_normalization": True},
    }  # fmt: skip


def build_ppo(env: TrackingEnv, cfg: TrackerConfig, device: str = "cpu", multi_gpu: dict | None = None):
    from rsl_rl.algorithms import PPO

    rcfg = rsl_cfg(cfg)
    rcfg["multi_gpu"] = multi_gpu
    with contextlib.redirect_stdout(io.StringIO()) as out:  # rsl-rl prints the models
        alg = PPO.construct_algorithm(env.get_observations(), env, rcfg, device)
    log.debug("%s", out.getvalue())
    return alg


def distributed_setup(device: str) -> tuple[dict | None, str]:
    """torchrun support (WORLD_SIZE > 1): one env + PPO replica per rank, gradients all-reduced by rsl-rl.

    CUDA devices use NCCL (cuda:LOCAL_RANK); on CPU, gloo (handy to test the path without GPUs).
    """
    world = int(os.getenv("WORLD_SIZE", "1"))
    if world <= 1:
        return None, device
    rank, local = int(os.getenv("RANK", "0")), int(os.getenv("LOCAL_RANK", "0"))
    if device.startswith("cuda"):
        device = f"cuda:{local}"
        torch.cuda.set_device(local)
    if not torch.distributed.is_initialized():
        torch.distributed.init_process_group("nccl" if device.startswith("cuda") else "gloo", rank=rank,
                                             world_size=world)  # fmt: skip
    return {"global_rank": rank, "local_rank": local, "world_size": world}, device


def _sync_normalizers(alg) -> None:
    """Give every rank rank 0's observation statistics (each rank updates from its own envs)."""
    for model in (alg.actor, alg.critic):
        for buf in model.obs_normalizer.buffers():
            torch.distributed.broadcast(buf, src=0)


@contextlib.contextmanager
def frozen_normalizers(alg):
    """Hold the observation normalisers fixed during a rollout.

    rsl-rl updates them at every env step, so the actions' stored distribution no longer matches what
    the same network computes at update time; with few envs that drift alone exceeds the adaptive
    schedule's KL target and pins the learning rate at its floor. We update them once per iteration,
    after the PPO update, from the same observations instead.
    """
    models = [alg.actor, alg.critic]
    flags = [m.obs_normalization for m in models]
    for m in models:
        m.obs_normalization = False  # update_normalization() becomes a no-op; forward still normalises
    try:
        yield
    finally:
        for m, f in zip(models, flags, strict=True):
            m.obs_normalization = f


def update_normalizers(alg, observations: list) -> None:
    if not observations:
        return
    from tensordict import TensorDict

    batch = TensorDict.cat([o.clone() for o in observations], dim=0)
    with torch.no_grad():
        alg.actor.update_normalization(batch)
        alg.critic.update_normalization(batch)


def warm_up_normalizers(alg, env: TrackingEnv, steps: int):
    """Fill the observation statistics from one rollout of the initial policy before the first update,
    so the first rollout and update already see normalised inputs instead of raw ones (joint velocities
    of tens of rad/s). (The 1e-5 learning-rate floor of the old runs came from the adaptive KL schedule
    with small batches, not from this: the cpu preset uses a fixed rate.)"""
    seen = []
    with torch.inference_mode():
        obs = env.get_observations()
        for _ in range(steps):
            obs, _, _, _ = env.step(alg.actor(obs, stochastic_output=True))
            seen.append(obs)
    update_normalizers(alg, seen)
    return obs


def _normalizer_state(norm) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in norm.state_dict().items()}


def _merge_normalizer(norm, old: dict[str, torch.Tensor], constant: float = 1e-3) -> torch.Tensor:
    """Keep the source run's statistics; take the new ones on the dimensions that were constant in the
    source run (std < ``constant``) but vary here, e.g. the reference joints of a stand-only run.
    Returns the mask of replaced dimensions."""
    replace = (old["_std"] < constant) & (norm._std >= constant)
    for key in ("_mean", "_var", "_std"):
        getattr(norm, key).copy_(torch.where(replace, getattr(norm, key), old[key]))
    norm.count.copy_(old["count"])
    log.info("observation statistics: %d of %d dimensions re-estimated on these motions", int(replace.sum()),
             replace.numel())  # fmt: skip
    return replace[0]


class RunDir:
    """runs/NAME: config.json, checkpoints/model_*.pt, tb/, metrics.jsonl, train.log."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.ckpt_dir = self.path / "checkpoints"

    def checkpoints(self) -> list[Path]:
        files = list(self.ckpt_dir.glob("model_*.pt")) if self.ckpt_dir.is_dir() else []
        return sorted(files, key=lambda p: int(p.stem.split("_")[1]))

    def latest(self) -> Path | None:
        c = self.checkpoints()
        return c[-1] if c else None

    def config(self) -> TrackerConfig:
        return config_from_dict(json.loads((self.path / "config.json").read_text()))


def _rng_state(env: TrackingEnv) -> dict:
    return {"torch": torch.get_rng_state(), "numpy_env": env.rng.bit_generator.state}


def save_checkpoint(run: RunDir, alg, env: TrackingEnv, it: int, stats: dict, keep: int,
                    path: Path | None = None) -> Path:  # fmt: skip
    """``checkpoints/model_IT.pt`` (the last ``keep`` kept), or ``path`` (never rotated: ``checkpoints/best.pt``)."""
    run.ckpt_dir.mkdir(parents=True, exist_ok=True)
    state = {
        **alg.save(), "iter": it, "stats": stats, "sampler": env.sampler.state_dict(), "rng": _rng_state(env),
        "learning_rate": alg.learning_rate, "assist": env.assist, "dr_scale": env.dr_scale,
        "clips": [c.name for c in env.lib.clips],
    }  # fmt: skip
    rotated = path is None
    path = run.ckpt_dir / f"model_{it}.pt" if rotated else path
    atomic_write(path, lambda tmp: torch.save(state, tmp, pickle_protocol=pickle.HIGHEST_PROTOCOL))
    for old in run.checkpoints()[:-keep] if rotated else ():
        old.unlink(missing_ok=True)
    return path


def eval_score(row: dict) -> float:
    """Of a metrics row with an evaluation, what the best checkpoint is kept by: Succ less 1e-4 per mm of MPJPE and
    of global MPJPE, so 1 m of drift costs about one of 12 clips (the robot bench fails a bow or squat that travels
    0.6 m, which Succ and the local MPJPE never see). Rows logged before the drift was (session 23) do not compete."""
    if "eval_g_mpjpe" not in row:
        return -np.inf
    return float(row["eval_succ"]) - 1e-4 * (float(row["eval_mpjpe"]) + float(row["eval_g_mpjpe"]))


def best_eval_score(run: RunDir) -> float:
    """The best evaluation in the run's metrics so far (the zero-shot baseline included); -inf without one."""
    path = run.path / "metrics.jsonl"
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []
    return max((eval_score(r) for r in rows if "eval_succ" in r), default=-np.inf)


class _NullWriter:
    """TensorBoard stand-in for ranks other than 0."""

    def add_scalar(self, *args, **kwargs) -> None:
        pass

    def close(self) -> None:
        pass


class _StopFlag:
    """SIGTERM/SIGINT finish the current iteration and checkpoint it, so a kill loses nothing finished."""

    def __init__(self):
        import signal
        import threading

        self.requested = False
        self._old = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                self._old[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum, frame) -> None:
        if self.requested:  # second signal: stop now
            raise KeyboardInterrupt
        self.requested = True
        log.warning("signal %d: finishing this iteration, then saving a checkpoint", signum)

    def restore(self) -> None:
        import signal

        for sig, old in self._old.items():
            signal.signal(sig, old)


class PeriodicEval:
    """Succ and MPJPE of the current actor on fixed motion windows (DR on, as ``textop track eval --dr on``), for
    learning curves against samples that answer "how good is it now" rather than "how long are episodes"."""

    def __init__(self, motions, every: int, window_s: float = 10.0, max_windows: int = 24, seed: int = 0):
        from textop.tracker.evaluate import windows
        from textop.tracker.motion_lib import read_motion_paths

        clips = windows([(n, m) for n, m, _ in read_motion_paths(motions)], window_s)
        if not clips:
            raise ValueError(f"--eval-motions {motions}: no motion windows of {window_s:g} s there")
        rng = np.random.default_rng(seed)
        keep = sorted(rng.choice(len(clips), min(max_windows, len(clips)), replace=False))
        self.clips, self.every, self.seed = [clips[i] for i in keep], every, seed

    def due(self, it: int) -> bool:
        return self.every > 0 and (it + 1) % self.every == 0

    def __call__(self, alg, cfg: TrackerConfig) -> dict:
        from textop.tracker import metrics as M
        from textop.tracker.evaluate import actor_driver, run_policy

        driver = actor_driver(alg.actor, cfg)
        results, _, _ = run_policy(driver, self.clips, dr=True, seed=self.seed)
        return M.eval_row(M.summarize([M.clip_metrics(p, r, fell) for _, p, r, fell in results]))


def _eval_summary(row: dict) -> str:
    keys = [k for k in row if k.startswith("eval_") and k.endswith(("_succ", "_mpjpe")) and k != "eval_s"]
    return "  ".join(f"{k[5:]} {row[k]:.3g}" for k in keys)


def anchor_columns(actor, cfg: TrackerConfig) -> slice | None:
    """The first-layer columns of a wbt actor's appended anchor input, where ``ppo.anchor_lr_scale`` applies."""
    from textop.control import wbt as W

    if cfg.ppo.anchor_lr_scale == 1.0 or not cfg.env.obs.wbt_anchor or cfg.env.obs.actor != "wbt":
        return None
    width = actor.mlp[0].weight.shape[1]
    if width != W.OBS_DIM + W.ANCHOR_TERM[1]:
        raise ValueError(f"ppo.anchor_lr_scale: a wbt actor with the anchor input reads "
                         f"{W.OBS_DIM + W.ANCHOR_TERM[1]} inputs, this one {width}")  # fmt: skip
    return slice(W.OBS_DIM, width)


def train(motions, out: str | os.PathLike, cfg: TrackerConfig | None = None, resume: bool = False,
          iterations: int | None = None, progress: bool = True,
          init: str | os.PathLike | None = None, evaluator: PeriodicEval | None = None) -> Path:  # fmt: skip
    """Train (or resume) a tracker run; returns the last checkpoint path.

    ``init``: a new run starts from another run's checkpoint (actor and critic weights; fresh optimiser,
    sampler and counters) — fine-tuning on other motions or another curriculum stage. Observations that
    were constant in the source run but vary here get statistics from this run's motions (a stand-only
    run has std ~0 on the reference and would scale any moving reference by ~100, giving huge actions)
    and zero first-layer weights, so the new run begins with the source's behaviour.
    """
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    run = RunDir(out)
    main_rank = int(os.getenv("RANK", "0")) == 0
    if resume:
        if not (run.path / "config.json").is_file():
            raise FileNotFoundError(f"--resume: no run at {run.path} (config.json missing)")
        cfg = run.config()
    else:
        if run.latest() is not None:
            raise FileExistsError(f"{run.path} already holds checkpoints; pass --resume or choose another --out")
        cfg = cfg or TrackerConfig()
        if main_rank:
            run.path.mkdir(parents=True, exist_ok=True)
            text = json.dumps(cfg.to_dict(), indent=1)
            atomic_write(run.path / "config.json", lambda tmp: Path(tmp).write_text(text))
    multi, device = distributed_setup(cfg.device)
    rank = multi["global_rank"] if multi else 0
    torch.set_num_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed + rank)
    lib = MotionLibrary.from_paths(motions)
    env = TrackingEnv(cfg.env, lib, seed=cfg.seed + rank, device="cpu")
    alg = build_ppo(env, cfg, device, multi)
    if cfg.env.obs.actor == "wbt":
        from textop.tracker.wbt_export import freeze_normalizer

        freeze_normalizer(alg.actor)
    start_it, stats = 0, {"steps": 0, "wall_s": 0.0}
    ckpt = run.latest() if resume else None
    if ckpt is not None:
        state = torch.load(ckpt, weights_only=False, map_location=device)
        alg.load(state, None, strict=True)
        alg.learning_rate = state.get("learning_rate", alg.learning_rate)
        env.sampler.load_state_dict(state["sampler"])
        env.assist = state.get("assist", env.assist)
        env.dr_scale = state.get("dr_scale", env.dr_scale)
        if rank == 0:
            torch.set_rng_state(state["rng"]["torch"])
            env.rng.bit_generator.state = state["rng"]["numpy_env"]
        start_it, stats = state["iter"] + 1, state["stats"]
        log.info("resumed %s at iteration %d (%d samples, %.1f h)", ckpt, start_it, stats["steps"],
                 stats["wall_s"] / 3600)  # fmt: skip
    if init is not None and ckpt is None:
        src = torch.load(init, weights_only=False, map_location=device)
        alg.actor.load_state_dict(src["actor_state_dict"])
        alg.critic.load_state_dict(src["critic_state_dict"])
        log.info("initialised from %s (iteration %d of its run)", init, src.get("iter", -1))
    if cfg.ppo.actor_init == "wbt" and ckpt is None and init is None:
        from textop.tracker.wbt_export import load_into_model

        load_into_model(alg.actor)  # the warm start: holosoma's whole-body tracking policy, exactly
        log.info("actor initialised from the wbt policy (%s)", cfg.ppo.actor_init)
    elif cfg.ppo.actor_init not in ("", "wbt"):
        raise ValueError(f"ppo.actor_init must be '' or 'wbt', got {cfg.ppo.actor_init!r}")
    if cfg.ppo.zero_init_actor and ckpt is None and init is None:
        with torch.no_grad():  # a residual's first action is zero: the run starts as its base controller
            alg.actor.mlp[-1].weight.zero_()
            alg.actor.mlp[-1].bias.zero_()
    if multi:
        alg.broadcast_parameters()
        _sync_normalizers(alg)
    total = cfg.max_iterations if iterations is None else start_it + iterations
    writer = SummaryWriter(str(run.path / "tb"), purge_step=start_it) if main_rank else _NullWriter()
    metrics = open(run.path / "metrics.jsonl", "a") if main_rank else open(os.devnull, "w")
    window = {k: deque(maxlen=200) for k in ("return", "length", "success")}
    obs = env.get_observations()
    if ckpt is None:
        kept = [_normalizer_state(m.obs_normalizer) for m in (alg.actor, alg.critic)] if init is not None else None
        for model in (alg.actor, alg.critic):
            model.obs_normalizer.count.zero_()  # the warm-up's statistics replace the current ones
        obs = warm_up_normalizers(alg, env, cfg.ppo.steps_per_env)
        if kept is not None:
            for model, old in zip((alg.actor, alg.critic), kept, strict=True):
                fresh = _merge_normalizer(model.obs_normalizer, old)
                with torch.no_grad():  # inputs the source never saw vary start with no effect
                    model.mlp[0].weight[:, fresh] = 0.0
    if getattr(evaluator, "baseline", False) and main_rank and ckpt is None:  # the curves' start (e.g. zero-shot)
        t3 = time.perf_counter()
        row = {"it": -1, "steps": 0, "wall_s": 0.0, **evaluator(alg, cfg), "eval_s": 0.0}
        row["eval_s"] = round(time.perf_counter() - t3, 1)
        metrics.write(json.dumps(row) + "\n")
        metrics.flush()
        log.info("evaluation before training: %s", _eval_summary(row))
    best_score = best_eval_score(run) if main_rank else -np.inf  # the evaluations so far, a resumed run's included
    alg.train_mode()
    bar = tqdm(range(start_it, total), initial=start_it, total=total, disable=not (progress and main_rank),
               dynamic_ncols=True,
               desc="train")  # fmt: skip
    n_per_it = cfg.ppo.steps_per_env * env.num_envs * (multi["world_size"] if multi else 1)
    obs = obs.to(device)
    last = None
    last_save = time.perf_counter()
    stop = _StopFlag()
    anchor = anchor_columns(alg.actor, cfg)  # checked once, before the first rollout
    try:
        for it in bar:
            t0 = time.perf_counter()
            rew_sum = 0.0
            seen = []
            with torch.inference_mode(), frozen_normalizers(alg):
                for _ in range(cfg.ppo.steps_per_env):
                    actions = alg.act(obs)
                    obs, rewards, dones, extras = env.step(actions)
                    obs, rewards, dones = obs.to(device), rewards.to(device), dones.to(device)
                    alg.process_env_step(obs, rewards, dones, extras)
                    seen.append(obs)
                    rew_sum += float(rewards.mean())
                    ep = extras["episodes"]
                    for k in window:
                        if k in ep:
                            window[k].extend(np.asarray(ep[k], dtype=float).tolist())
                    if ep:
                        for k, v in ep.items():
                            if k.startswith("rew_"):
                                writer.add_scalar(f"reward_terms/{k[4:]}", float(np.mean(v)), it)
                alg.compute_returns(obs)
            t1 = time.perf_counter()
            warming = it < cfg.ppo.critic_warmup
            kept_actor = {k: v.clone() for k, v in alg.actor.state_dict().items()} if warming else None
            moved = anchor is not None and not warming  # the anchor columns' update, to be scaled below
            before = alg.actor.mlp[0].weight[:, anchor].detach().clone() if moved else None
            losses = alg.update()
            if kept_actor is not None:  # critic warm-up: only the value function moved
                alg.actor.load_state_dict(kept_actor)
            elif before is not None:
                with torch.no_grad():
                    w = alg.actor.mlp[0].weight
                    w[:, anchor] = before + cfg.ppo.anchor_lr_scale * (w[:, anchor] - before)
            update_normalizers(alg, seen)
            if multi:
                _sync_normalizers(alg)
            t2 = time.perf_counter()
            if env.assist > 0 and len(window["length"]) >= window["length"].maxlen // 2:
                env.update_assist(float(np.mean(window["length"])))
            if env.dr_scale < 1.0 and len(window["length"]) >= window["length"].maxlen // 2:
                env.update_dr_scale(float(np.mean(window["length"])))
            stats["steps"] += n_per_it
            stats["wall_s"] += t2 - t0
            row = {
                "it": it, "steps": stats["steps"], "wall_s": round(stats["wall_s"], 1),
                "reward": rew_sum / cfg.ppo.steps_per_env,
                "ep_return": float(np.mean(window["return"])) if window["return"] else 0.0,
                "ep_len": float(np.mean(window["length"])) if window["length"] else 0.0,
                "success": float(np.mean(window["success"])) if window["success"] else 0.0,
                "fps": n_per_it / (t2 - t0), "collect_s": t1 - t0, "learn_s": t2 - t1, "lr": alg.learning_rate,
                "assist": env.assist, "dr_scale": env.dr_scale,
                "action_std": float(alg.get_policy().output_std.detach().mean()),
                **{f"loss_{k}": v for k, v in losses.items()},
            }  # fmt: skip
            if evaluator is not None and main_rank and evaluator.due(it):
                t3 = time.perf_counter()
                row.update(evaluator(alg, cfg))
                row["eval_s"] = round(time.perf_counter() - t3, 1)
                log.info("it %d (%d samples) evaluation: %s", it, row["steps"], _eval_summary(row))
                if eval_score(row) > best_score:  # PPO can lose what it learnt: keep the best policy
                    best_score, best = eval_score(row), run.ckpt_dir / "best.pt"
                    save_checkpoint(run, alg, env, it, stats, cfg.keep_checkpoints, path=best)
                    log.info("best evaluation so far: %s", best)
            for k, v in row.items():
                if k != "it":
                    writer.add_scalar(f"train/{k}", v, it)
            metrics.write(json.dumps(row) + "\n")
            metrics.flush()
            bar.set_postfix(rew=f"{row['reward']:.3f}", ep_len=f"{row['ep_len']:.0f}", succ=f"{row['success']:.2f}",
                            assist=f"{env.assist:.2f}", fps=f"{row['fps']:.0f}")  # fmt: skip
            if not progress and main_rank and it % 10 == 0:
                log.info("it %d  steps %d  reward %.4f  ep_len %.1f  success %.2f  assist %.3f  fps %.0f  lr %.1e", it,
                         row["steps"], row["reward"], row["ep_len"], row["success"], row["assist"], row["fps"],
                         row["lr"])  # fmt: skip
            timed = cfg.save_every_s > 0 and time.perf_counter() - last_save >= cfg.save_every_s
            if main_rank and ((it + 1) % cfg.save_interval == 0 or it == total - 1 or stop.requested or timed):
                last = save_checkpoint(run, alg, env, it, stats, cfg.keep_checkpoints)
                last_save = time.perf_counter()
            if stop.requested:
                log.warning("stopped by signal after iteration %d; checkpoint %s (resume with --resume)", it, last)
                break
    finally:
        stop.restore()
        writer.close()
        metrics.close()
        env.close()
    return last or run.latest()


def load_policy(run_or_ckpt: str | os.PathLike):
    """(actor MLPModel in eval mode, TrackerConfig, checkpoint dict) from a run folder or a .pt file."""
    p = Path(run_or_ckpt)
    run = RunDir(p if p.is_dir() else p.parent.parent)
    ckpt = run.latest() if p.is_dir() else p
    if ckpt is None:
        raise FileNotFoundError(f"no checkpoint in {p}")
    cfg = run.config()
    state = torch.load(ckpt, weights_only=False, map_location="cpu")
    from rsl_rl.models import MLPModel
    from tensordict import TensorDict

    from textop.tracker.env import obs_layout

    o = cfg.env.obs
    lay = obs_layout(o.future_steps, privileged_actor=o.privileged_actor, actor=o.actor, wbt_anchor=o.wbt_anchor)
    dummy = TensorDict({"actor": torch.zeros(1, lay.actor_dim), "critic": torch.zeros(1, lay.critic_dim)},
                       batch_size=[1])  # fmt: skip
    acfg = rsl_cfg(cfg)["actor"]
    acfg.pop("class_name")
    actor = MLPModel(dummy, {"actor": ["actor"], "critic": ["critic"]}, "actor", 29, **acfg)
    actor.load_state_dict(state["actor_state_dict"])
    actor.eval()
    return actor, cfg, state

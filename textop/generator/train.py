"""Two-stage training: the VAE (rec + KL + geometric), then the latent denoiser on the frozen VAE
(simple + rec + geometric), each with a self-rollout curriculum over N_prim consecutive primitives.

Every random draw (batches, rollout masks, diffusion steps and noise, text dropout) comes from one
seeded ``torch.Generator`` per process; it, the global torch RNG (dropout), the model and the
optimizer go into each checkpoint, so ``resume`` continues exactly where the checkpoint was taken.
Multi-process via ``torchrun`` (DDP; gloo on CPU): each rank draws its own share of the batch.

The per-frame representation is ``config.data.representation``. For window-relative ones
(beyondmimic: root pose relative to the window's first frame) every primitive's (history + future)
is rebased to its first frame before normalising, and a rolled-out history is rebased the same way.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import random
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from textop.errors import TextopError
from textop.generator.batches import Batcher, TextTable
from textop.generator.config import GeneratorConfig
from textop.generator.diffusion import q_sample
from textop.generator.losses import GeometricLoss, huber
from textop.generator.model import MotionGenerator
from textop.generator.objectives import LDMObjective, VAEObjective, split_primitive

log = logging.getLogger(__name__)

CHECKPOINT_FORMAT = 1


class TrainError(TextopError, RuntimeError):
    pass


# --------------------------------------------------------------------------------------------- driver
@dataclass
class TrainResult:
    out: Path
    stage: str
    step: int
    last_losses: dict


def _dist_info():
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    return rank, world


class Trainer:
    STAGES = ("vae", "ldm")

    def __init__(self, config: GeneratorConfig, data, out, resume: bool = False, threads: int | None = None,
                 motions=None, overrides=(), init=None, init_stage: str = "ldm"):  # fmt: skip
        """``init``: a model.pt to continue from (a new run in ``out``): its VAE, denoiser and feature statistics,
        straight into the LDM stage (the latent space stays the one the init model learnt), or with
        ``init_stage="vae"`` first fine-tuning its VAE (new data whose motion the old decoder does not produce)."""
        if init_stage not in ("vae", "ldm"):
            raise TrainError(f"init stage must be 'vae' or 'ldm', got {init_stage!r}")
        self.rank, self.world = _dist_info()
        if self.world > 1 and not torch.distributed.is_initialized():
            torch.distributed.init_process_group("gloo")
        if threads:
            torch.set_num_threads(threads)
        self.out = Path(out)
        self.ckpt_path = self.out / "checkpoints" / "last.pt"
        self.model_path = self.out / "model.pt"
        if resume:
            if not self.ckpt_path.is_file():
                raise TrainError(f"--resume: no checkpoint at {self.ckpt_path}")
            ck = torch.load(self.ckpt_path, map_location="cpu", weights_only=False)
            config = GeneratorConfig.from_dict(ck["config"])
            if overrides:
                from textop.overrides import apply_overrides

                saved = GeneratorConfig.from_dict(ck["config"])
                apply_overrides(config, overrides)
                # canonical_side only changes which primitives get a loss, so a run may switch it on
                layout = dataclasses.replace(config.data, canonical_side=saved.data.canonical_side)
                if (config.vae, config.denoiser, layout) != (saved.vae, saved.denoiser, saved.data):
                    raise TrainError("--resume can change training settings only, not the model or data layout")
                log.info("resuming with overrides %s", list(overrides))
        elif self.ckpt_path.is_file():
            raise TrainError(f"{self.out} already has a checkpoint: pass --resume or choose another --out")
        self.config = cfg = config
        from textop.motion.representations import get_representation

        try:
            self.representation = get_representation(cfg.data.representation)
        except ValueError as e:
            raise TrainError(str(e)) from None
        if cfg.train.batch_size % self.world:
            raise TrainError(f"batch {cfg.train.batch_size} not divisible by {self.world} processes")
        self.local_batch = cfg.train.batch_size // self.world

        from textop.data.primitives import build_datasets

        if data is None and motions is None:
            data = ck.get("data") if resume else None
            if data is None:
                raise TrainError("no training data given (--data DIR)")
        self.data = str(data) if data is not None else None
        train_ds, val_ds, stats = build_datasets(motions if motions is not None else data, cfg.data)
        self.train_ds, self.val_ds = train_ds, val_ds
        with_paraphrases, with_unstyled = cfg.train.paraphrase > 0, cfg.train.style_drop > 0
        if resume:
            wanted = TextTable.wanted([train_ds, val_ds], with_paraphrases, with_unstyled)
            self.table = TextTable(ck["texts"], ck["text_emb"]).extended(wanted, cfg.text_encoder)
        else:
            self.table = TextTable.build([train_ds, val_ds], cfg.text_encoder, with_paraphrases, with_unstyled)
        # The model's texts are its data's labels; the paraphrases it also learnt are known by their label
        # (textop.text.understand), so a command in other words is understood as the label it means.
        self.labels = TextTable.wanted([train_ds, val_ds], False, with_unstyled)[1:]
        self.train_b = Batcher(train_ds, self.table, cfg.train.text_balance)
        if with_unstyled:
            counts = np.bincount(self.train_b.text_idx.ravel(), minlength=len(self.table.texts))
            self.table.keep_well_covered_styles(counts)
            takers = sorted({self.table.texts[c] for i, c in enumerate(self.table.content.tolist()) if c != i})
            log.info("style_drop: %d labels also learn from their styled clips: %s", len(takers), ", ".join(takers))
        self.val_b = Batcher(val_ds, self.table) if len(val_ds) else None

        torch.manual_seed(cfg.train.seed)
        self.model = MotionGenerator(cfg, stats)
        if init is not None and not resume:
            start = MotionGenerator.load(init)
            if (start.config.vae, start.config.denoiser) != (cfg.vae, cfg.denoiser):
                raise TrainError(f"--init {init}: its network sizes differ from this run's config")
            self.model.load_state_dict(start.state_dict())
        if self.table.emb.shape[1] != cfg.denoiser.text_dim:
            raise TrainError(
                f"text encoder {cfg.text_encoder!r} gives {self.table.emb.shape[1]}-d embeddings, "
                f"config expects text_dim={cfg.denoiser.text_dim}"
            )
        self.geo = GeometricLoss(cfg.loss, fps=50.0, representation=self.representation)
        log.info("representation %s (%d-d)", self.representation.name, self.representation.dim)
        self.gen = torch.Generator().manual_seed(cfg.train.seed * 1000 + self.rank)
        self.ema = None
        self.stage, self.step = "vae", 0
        self.opt = None
        if resume:
            self._restore(ck)
        else:
            self._new_stage("ldm" if init is not None and init_stage == "ldm" else "vae")
        self.writer = None
        self._stop = False
        self.last_losses: dict = {}

    # ---- stage / checkpoint helpers
    def _stage_cfg(self, stage=None):
        return getattr(self.config.train, stage or self.stage)

    def _new_stage(self, stage: str):
        self.stage, self.step = stage, 0
        if stage == "vae":
            params = list(self.model.vae.parameters())
            self.objective = VAEObjective(self.model, self.geo)
        else:
            for p in self.model.vae.parameters():
                p.requires_grad_(False)
            params = list(self.model.denoiser.parameters())
            self.objective = LDMObjective(self.model, self.geo)
        self.opt = torch.optim.Adam(params, lr=self._stage_cfg().lr)
        decay = self.config.train.ema_decay
        self.ema = None
        if stage == "ldm" and decay > 0:
            from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

            self.ema = AveragedModel(self.model.denoiser, multi_avg_fn=get_ema_multi_avg_fn(decay))
        self.wrapped = self.objective
        if self.world > 1:
            self.wrapped = nn.parallel.DistributedDataParallel(self.objective)

    def _restore(self, ck):
        if ck.get("format") != CHECKPOINT_FORMAT:
            raise TrainError(f"{self.ckpt_path}: unknown checkpoint format")
        self.model.load_state_dict(ck["model"])
        step = ck["step"]
        if ck["stage"] == "done":
            ldm_done = GeneratorConfig.from_dict(ck["config"]).train.ldm.steps
            if self.config.train.ldm.steps <= ldm_done or ck.get("optimizer") is None:
                self.stage, self.step = "done", 0
                return
            ck, step = {**ck, "stage": "ldm"}, ldm_done  # --set train.ldm.steps=N asked for a longer LDM stage
            log.info("continuing the finished LDM stage from step %d to %d", step, self.config.train.ldm.steps)
        self._new_stage(ck["stage"])
        self.step = step
        self.opt.load_state_dict(ck["optimizer"])
        if self.ema is not None and ck.get("ema") is not None:  # without one, the average starts here
            self.ema.load_state_dict(ck["ema"])
        rng = ck["rng"][self.rank] if self.rank < len(ck["rng"]) else ck["rng"][0]
        self.gen.set_state(rng["gen"])
        torch.set_rng_state(rng["torch"])
        np.random.set_state(rng["numpy"])  # noqa: NPY002 - restoring whatever a library drew
        random.setstate(rng["python"])

    def _rng_state(self):
        return {"gen": self.gen.get_state(), "torch": torch.get_rng_state(), "numpy": np.random.get_state(),  # noqa: NPY002
                "python": random.getstate()}  # fmt: skip

    def checkpoint(self):
        rng = [self._rng_state()]
        if self.world > 1:
            rng = [None] * self.world
            torch.distributed.all_gather_object(rng, self._rng_state())
        if self.rank != 0:
            return
        from textop.motion.motion import atomic_write

        ck = {
            "format": CHECKPOINT_FORMAT,
            "config": self.config.to_dict(),
            "stage": self.stage,
            "step": self.step,
            "model": self.model.state_dict(),
            "optimizer": self.opt.state_dict() if self.opt is not None else None,
            "ema": self.ema.state_dict() if self.ema is not None else None,
            "rng": rng,
            "texts": self.table.texts,
            "text_emb": self.table.emb.numpy(),
            "labels": self.labels,
            "data": self.data,
            "time": time.time(),
        }
        self.ckpt_path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(self.ckpt_path, lambda tmp: torch.save(ck, tmp))
        if self.stage in ("ldm", "done"):
            self.save_model()

    def save_model(self):
        from textop.generator.stream import rest_history

        if self.rank != 0:
            return
        meta = {
            "stage": self.stage, "stage_step": self.step, "texts": self.labels,
            "rest_history": rest_history(self.train_ds),
            "train_summary": {k: v for k, v in self.train_ds.summary().items() if k != "primitive_texts"},
        }  # fmt: skip
        with self.averaged_weights():
            self.model.save(self.model_path, meta=meta)

    @contextlib.contextmanager
    def averaged_weights(self):
        """The denoiser holds the EMA weights inside the block (where the run keeps an average)."""
        if self.ema is None:
            yield
            return
        raw = {k: v.clone() for k, v in self.model.denoiser.state_dict().items()}
        self.model.denoiser.load_state_dict(self.ema.module.state_dict())
        try:
            yield
        finally:
            self.model.denoiser.load_state_dict(raw)

    # ---- one optimisation step
    def _draw(self):
        cfg, n, b = self.config, self.config.data.num_primitives, self.local_batch
        windows, tidx = self.train_b.sample(b, self.gen)
        p = self._stage_cfg().rollout_prob(self.step)
        rollout = torch.rand(b, n, generator=self.gen) < p
        if self.stage == "vae":
            eps = torch.randn(b, n, cfg.vae.latent_tokens, cfg.vae.latent_dim, generator=self.gen)
            return (windows, rollout, eps), p
        if cfg.train.style_drop > 0:
            tidx = self.table.drop_style(tidx, cfg.train.style_drop, self.gen)
        if cfg.train.paraphrase > 0:
            tidx = self.table.paraphrase(tidx, cfg.train.paraphrase, self.gen)
        text = self.table.emb[tidx]
        keep = torch.rand(b, n, generator=self.gen) >= cfg.train.text_dropout
        text = text * keep[..., None]
        k = torch.randint(1, cfg.diffusion.steps + 1, (b, n), generator=self.gen)
        noise = torch.randn(b, n, cfg.vae.latent_tokens, cfg.vae.latent_dim, generator=self.gen)
        if not cfg.data.canonical_side:
            return (windows, text, k, noise, rollout), p
        learn = ~(self.table.left_only[tidx] & keep)  # a dropped text is the null condition: learnt
        return (windows, text, k, noise, rollout, learn), p

    def train_step(self) -> dict:
        sc = self._stage_cfg()
        for g in self.opt.param_groups:
            g["lr"] = sc.lr_at(self.step)
        self.objective.train()
        if self.stage == "ldm":
            self.model.vae.eval()  # frozen: no dropout
        args, p = self._draw()
        loss, terms = self.wrapped(*args)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        gn = nn.utils.clip_grad_norm_([q for g in self.opt.param_groups for q in g["params"]],
                                      self.config.train.grad_clip)  # fmt: skip
        self.opt.step()
        if self.ema is not None:
            self.ema.update_parameters(self.model.denoiser)
        self.step += 1
        out = {"loss": float(loss.detach()), **{k: float(v.detach()) for k, v in terms.items()}}
        out.update(rollout_p=p, lr=self.opt.param_groups[0]["lr"], grad_norm=float(gn))
        return out

    # ---- validation and latent statistics
    def validate(self, n: int = 256) -> dict:
        with self.averaged_weights():
            return self._validate(n)

    @torch.no_grad()
    def _validate(self, n: int) -> dict:
        if self.val_b is None:
            return {}
        g = torch.Generator().manual_seed(12345)
        idx = torch.randint(len(self.val_ds), (n,), generator=g).numpy()
        if self.config.data.canonical_side:  # left-side texts are never learnt as such
            idx = idx[~self.table.left_only[self.val_b.text_idx[idx, 0]].numpy()]
        windows, tidx = self.val_b.get(idx)
        n = len(idx)
        d = self.config.data
        self.model.eval()
        x = self.model.normalize(windows)
        hist, fut = split_primitive(self.model, windows, x, 0, d)
        vae = self.model.vae
        mu, _ = vae.encode(torch.cat([hist, fut], 1))
        out = {}
        if self.stage == "vae":
            pred = vae.decode(hist, mu)
        else:
            text = self.table.emb[tidx[:, 0]]
            k = torch.full((n,), self.config.diffusion.steps)
            noise = torch.randn(mu.shape, generator=g)
            z0 = mu / vae.latent_std
            zk = q_sample(self.model.schedule, z0, k, noise)
            z0_hat = self.model.denoiser(zk, k, hist, text)
            out["val_simple_kmax"] = float(huber(z0_hat, z0))
            pred = vae.decode(hist, z0_hat * vae.latent_std)
        raw_p, raw_g = self.model.denormalize(pred), self.model.denormalize(fut)
        dof = self.model.representation.dof_slice

        out["val_rec"] = float(huber(pred, fut))
        if dof is not None:  # beyondmimic has no joint angles
            out["val_dof_mae_rad"] = float((raw_p[..., dof] - raw_g[..., dof]).abs().mean())
        return out

    @torch.no_grad()
    def compute_latent_std(self, batches: int = 16):
        """Std of VAE means over training primitives: the denoiser works on z / std (unit scale)."""
        g = torch.Generator().manual_seed(self.config.train.seed + 777)
        self.model.eval()
        d = self.config.data
        mus = []
        for _ in range(batches):
            windows, _ = self.train_b.sample(min(256, self.config.train.batch_size), g)
            x = self.model.normalize(windows)
            hist, fut = split_primitive(self.model, windows, x, 0, d)
            mus.append(self.model.vae.encode(torch.cat([hist, fut], 1))[0])
        std = torch.cat(mus).std()
        if self.world > 1:
            torch.distributed.broadcast(std, 0)
        self.model.vae.latent_std.copy_(std)
        log.info("latent std = %.4f", float(std))

    # ---- main loop
    def _log(self, metrics: dict, gstep: int):
        if self.rank != 0:
            return
        if self.writer is None:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.writer = SummaryWriter(str(self.out / "tb"))
            except ImportError:  # tensorboard is optional
                self.writer = False
        if self.writer:
            for k, v in metrics.items():
                self.writer.add_scalar(f"{self.stage}/{k}", v, gstep)
        with open(self.out / "metrics.jsonl", "a") as f:
            f.write(json.dumps({"stage": self.stage, "step": self.step, "global_step": gstep, **metrics}) + "\n")

    def _on_signal(self, signum, frame):
        log.warning("signal %d: checkpointing after this step", signum)
        self._stop = True

    def run(self, stop_after: int | None = None, progress: bool = True) -> TrainResult:
        """Train until both stages are done, or until ``stop_after`` more steps (tests, slicing)."""
        from tqdm import tqdm

        self.out.mkdir(parents=True, exist_ok=True)
        if self.rank == 0:
            (self.out / "config.json").write_text(json.dumps(self.config.to_dict(), indent=2))
        old = None
        if self.world == 1:
            try:
                old = signal.signal(signal.SIGTERM, self._on_signal)
            except ValueError:  # not the main thread
                old = None
        done_steps = 0
        try:
            while self.stage != "done":
                sc = self._stage_cfg()
                offset = 0 if self.stage == "vae" else self.config.train.vae.steps
                bar = tqdm(total=sc.steps, initial=self.step, desc=self.stage, disable=not progress or self.rank != 0,
                           dynamic_ncols=True, mininterval=2.0)  # fmt: skip
                while self.step < sc.steps:
                    m = self.train_step()
                    self.last_losses = m
                    done_steps += 1
                    bar.update(1)
                    tc = self.config.train
                    if self.step % tc.log_every == 0 or self.step == sc.steps:
                        self._log(m, offset + self.step)
                        bar.set_postfix({k: f"{m[k]:.4g}" for k in ("loss", "rec", "rollout_p") if k in m})
                    if self.step % tc.val_every == 0 and self.rank == 0:
                        v = self.validate()
                        self._log(v, offset + self.step)
                        self.model.train()
                    if self.step % tc.checkpoint_every == 0:
                        self.checkpoint()
                    stop = self._stop or (stop_after is not None and done_steps >= stop_after)
                    if stop:
                        if self.step % tc.checkpoint_every != 0:
                            self.checkpoint()
                        bar.close()
                        return TrainResult(self.out, self.stage, self.step, m)
                bar.close()
                if self.stage == "vae":
                    self.compute_latent_std()
                    self._log(self.validate(), offset + self.step)
                    self._new_stage("ldm")
                else:
                    self.stage, self.step = "done", 0
                    self.checkpoint()
                    self.save_model()
                    self._log(self.validate(), offset + sc.steps)
                self.checkpoint()
        finally:
            if old is not None:
                signal.signal(signal.SIGTERM, old)
            if self.writer:
                self.writer.flush()
        return TrainResult(self.out, self.stage, self.step, self.last_losses)


def train(config: GeneratorConfig, data, out, resume: bool = False, threads: int | None = None,
          stop_after: int | None = None, progress: bool = True, motions=None, overrides=(),
          init=None, init_stage: str = "ldm") -> TrainResult:  # fmt: skip
    trainer = Trainer(config, data, out, resume=resume, threads=threads, motions=motions, overrides=overrides,
                      init=init, init_stage=init_stage)  # fmt: skip
    result = trainer.run(stop_after, progress)
    if torch.distributed.is_initialized():
        # Ranks leave together and close the group: one that exited while the other still talked to it aborted in
        # gloo's teardown ("terminate called without an active exception", SIGABRT; 1 in 4-5 DDP runs).
        torch.distributed.barrier()
        torch.distributed.destroy_process_group()
    return result


def model_from_checkpoint(path) -> MotionGenerator:
    """The model of a training checkpoint (its EMA weights where it kept them), with the checkpoint's texts
    and stage as metadata; the rest pose is the one the checkpoint's data implies only after `gen bundle --data`."""
    ck = torch.load(path, map_location="cpu", weights_only=False)
    if ck.get("format") != CHECKPOINT_FORMAT:
        raise TrainError(f"{path} is not a generator training checkpoint (format {ck.get('format')!r})")
    model = MotionGenerator(GeneratorConfig.from_dict(ck["config"]))
    model.load_state_dict(ck["model"])
    if ck.get("ema"):  # torch's AveragedModel of the denoiser: "module." + the denoiser's keys
        avg = {k[len("module.") :]: v for k, v in ck["ema"].items() if k.startswith("module.")}
        model.denoiser.load_state_dict(avg)
    texts = ck.get("labels") or list(ck.get("texts", []))[1:]  # checkpoints before "labels": the whole table
    model.meta.update({"stage": ck["stage"], "stage_step": ck["step"], "texts": list(texts)})
    return model

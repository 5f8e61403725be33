"""Typed configs of the motion generator with two presets.

``paper``: the exact values of TextOp's hyperparameter table (d512/FFN1024/4 heads, VAE 9 layers,
LDM 8 layers, latent 1x128, batch 512, lr 1e-4, K=5, CFG 5). ``cpu``: a model that trains in one
session on 2 CPU cores and samples a primitive in a few ms (see ``PRESETS`` for the reasoning).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from textop.config import Presets, from_dict
from textop.data.primitives import PrimitiveConfig


@dataclass
class TransformerConfig:
    d_model: int = 512
    ff_dim: int = 1024
    heads: int = 4
    layers: int = 9
    dropout: float = 0.1


@dataclass
class VAEConfig:
    net: TransformerConfig = field(default_factory=TransformerConfig)
    latent_dim: int = 128
    latent_tokens: int = 1
    logvar_clamp: float = 10.0


@dataclass
class DenoiserConfig:
    net: TransformerConfig = field(default_factory=lambda: TransformerConfig(layers=8))
    text_dim: int = 384


@dataclass
class DiffusionConfig:
    steps: int = 5
    schedule: str = "cosine"
    cosine_s: float = 0.008
    max_beta: float = 0.999
    variance: str = "beta"  # sigma_k^2 = beta_k as the paper; "posterior" = beta tilde
    cfg_scale: float = 5.0


@dataclass
class LossWeights:
    rec: float = 1.0
    kl: float = 1e-4
    simple: float = 1.0
    body_trans: float = 0.05
    body_rot: float = 0.01
    dof: float = 0.03
    dof_vel: float = 1e-5
    contact: float = 0.01
    # Beyond the paper (0 = the paper): foot height error on the frames where the data's foot swings (moves
    # > 0.5 m/s). The paper's contact rule marks nearly every walking frame as contact, so no term sees a swing.
    swing: float = 0.0
    # Beyond the paper: on the frames where the data's foot does not swing, L1 error of the foot's height and of
    # its per-frame horizontal displacement. L1, not Huber: a foot hovering 1 cm up or skating 1 cm a frame is
    # pushed as hard as a large error (Huber on metres hardly sees either). Measured (session 9, generator card):
    # 10 for 2500 steps ended the hover (both feet up 30 -> 2.5 % of walking frames) but "wave right hand"
    # then raised the left hand (0/6) and the validation loss rose; 2 half did both. Off unless asked for.
    stance: float = 0.0


@dataclass
class StageConfig:
    """One training stage: steps, teacher-forcing prefix, then a linear ramp of the rollout probability."""

    steps: int = 100_000
    teacher_steps: int = 15_000
    ramp_steps: int = 25_000
    max_rollout: float = 1.0
    lr: float = 1e-4
    lr_final_fraction: float = 0.0  # linear anneal of lr to this fraction at the end of the stage

    def rollout_prob(self, step: int) -> float:
        if step < self.teacher_steps:
            return 0.0
        if self.ramp_steps <= 0:
            return self.max_rollout
        return self.max_rollout * min(1.0, (step - self.teacher_steps) / self.ramp_steps)

    def lr_at(self, step: int) -> float:
        frac = min(1.0, step / max(1, self.steps))
        return self.lr * (1.0 - (1.0 - self.lr_final_fraction) * frac)


@dataclass
class TrainConfig:
    batch_size: int = 512
    grad_clip: float = 1.0
    text_dropout: float = 0.1
    # Windows are drawn with weight count(text)^-text_balance (0 = uniform, the paper's sampling).
    text_balance: float = 0.0
    # Exponential moving average of the denoiser's weights over the LDM stage (0 = off; the paper names
    # none): model.pt and validation use the average. A small model at guidance 5 changes behaviour from
    # one checkpoint to the next (the bundled lineage: 'stand' drifted a hand up at 38k steps, not at 35k).
    ema_decay: float = 0.0
    # Probability that a primitive's label is swapped for one of its paraphrases (textop.text.paraphrase)
    # in the LDM stage, so "walk forward" means `walk`; 0 = off (the paper trains on its labels as they are).
    paraphrase: float = 0.0
    # Probability that a styled label ("bow sadly") is trained as its content label ("bow"), LDM stage: the
    # content labels then mean every style of the motion (Bandai's "bow" alone is 3 s of data; its 15 styles 60 s).
    style_drop: float = 0.0
    vae: StageConfig = field(default_factory=lambda: StageConfig(100_000, 15_000, 25_000, 1.0))
    ldm: StageConfig = field(default_factory=lambda: StageConfig(300_000, 50_000, 50_000, 0.8))
    log_every: int = 50
    val_every: int = 2000
    checkpoint_every: int = 2000
    seed: int = 0
    workers_threads: int = 0  # torch threads per process; 0 = leave torch's default


@dataclass
class GeneratorConfig:
    preset: str = "paper"
    data: PrimitiveConfig = field(default_factory=PrimitiveConfig)
    vae: VAEConfig = field(default_factory=VAEConfig)
    denoiser: DenoiserConfig = field(default_factory=DenoiserConfig)
    diffusion: DiffusionConfig = field(default_factory=DiffusionConfig)
    loss: LossWeights = field(default_factory=LossWeights)
    train: TrainConfig = field(default_factory=TrainConfig)
    text_encoder: str = "minilm"

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> GeneratorConfig:
        return from_dict(cls, d)


def paper_config() -> GeneratorConfig:
    return GeneratorConfig(preset="paper")


def cpu_config() -> GeneratorConfig:
    """Small enough to train in a session on a 2-core machine shared by several people (we get
    ~0.3 of a core) and to sample a primitive in ~1-2 ms. d=96/FFN 192 makes a token-layer ~28x
    cheaper than the paper's d=512/FFN 1024; 3 VAE layers (1 in + 1 middle + 1 out, one skip) and
    3 LDM layers keep the architecture (distribution tokens, skips, token layout) intact. Latent
    1x48 is plenty for 8 frames of the small, 7-text corpus and easy for a small denoiser. Batch 32
    and lr 3e-4 because the budget is ~1.2x10^4 steps, not the paper's 4x10^5; the curricula keep
    the paper's proportions (teacher forcing, then a linear rollout ramp). One torch thread: with 2
    threads on a loaded 2-core machine OpenMP thrashes (measured 10x slower).
    """
    net_vae = TransformerConfig(d_model=96, ff_dim=192, heads=4, layers=3, dropout=0.1)
    net_ldm = TransformerConfig(d_model=96, ff_dim=192, heads=4, layers=3, dropout=0.1)
    return GeneratorConfig(
        preset="cpu",
        vae=VAEConfig(net=net_vae, latent_dim=48),
        denoiser=DenoiserConfig(net=net_ldm),
        train=TrainConfig(
            batch_size=32,
            vae=StageConfig(steps=1500, teacher_steps=250, ramp_steps=600, max_rollout=1.0, lr=3e-4,
                            lr_final_fraction=0.1),
            ldm=StageConfig(steps=10000, teacher_steps=500, ramp_steps=1500, max_rollout=0.8, lr=3e-4,
                            lr_final_fraction=0.1),
            log_every=10, val_every=250, checkpoint_every=50, paraphrase=0.25,
        ),
    )  # fmt: skip


PRESETS = Presets("generator", paper=paper_config, cpu=cpu_config)


def get_preset(name: str) -> GeneratorConfig:
    return PRESETS.get(name)

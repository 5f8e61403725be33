"""Typed configuration of the tracker: env (observations, rewards, terminations, DR), PPO, training.

Two presets: ``paper`` (the paper's appendix tables and hyperparameters) and ``cpu`` (what trains on
two CPU cores: fewer envs, a smaller MLP, same terms). Every table row is a field, so a term can be
switched off (weight 0 / enabled False) from the config without touching code.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from textop.config import Presets, from_dict
from textop.control.hybrid import HybridConfig
from textop.control.sim_model import SimConfig  # the simulated G1's settings: part of the training config
from textop.tracker.rewards import REWARD_TERMS


@dataclass
class ObsConfig:
    future_steps: int = 5  # reference frames t..t+4
    anchor_body: str = "pelvis"  # the paper's table tracks the reference pelvis
    noise: bool = True  # additive uniform noise on actor observations (BeyondMimic ranges)
    privileged_actor: bool = False  # actor sees the critic's 557-d input (the data-filtering tracker)
    # "tracker": the paper's 431-d actor input (textop.tracker.observations); "wbt": holosoma's whole-body policy's
    # 154-d input built by textop.control.wbt (one-step reference lag, yaw-aligned torso orientation), for a run
    # fine-tuned from that policy. The critic keeps the privileged tracker terms either way.
    actor: str = "tracker"
    # With the "wbt" actor: append the planar anchor (pelvis) position error (textop.control.wbt.ANCHOR_TERM) with
    # zero-initialised weights, so the fine-tuned policy can learn to stop drifting (its export reads the positions).
    wbt_anchor: bool = False
    noise_anchor_pos: float = 0.25
    noise_anchor_ori: float = 0.05
    noise_gravity: float = 0.05
    noise_lin_vel: float = 0.5
    noise_ang_vel: float = 0.2
    noise_joint_pos: float = 0.01
    noise_joint_vel: float = 0.5


@dataclass
class RewardConfig:
    """Weights and sigmas of the paper's reward table; weight 0 switches a term off."""

    pelvis_pos: float = 0.5
    pelvis_pos_sigma: float = 0.3
    pelvis_ori: float = 0.5
    pelvis_ori_sigma: float = 0.4
    body_pos: float = 1.0
    body_pos_sigma: float = 0.3
    body_ori: float = 1.0
    body_ori_sigma: float = 0.4
    body_lin_vel: float = 1.0
    body_lin_vel_sigma: float = 1.0
    body_ang_vel: float = 1.0
    body_ang_vel_sigma: float = 3.14
    action_rate: float = -0.1
    joint_limit: float = -10.0
    undesired_contact: float = -0.1
    feet_slide: float = -0.3
    soft_landing: float = -3.0e-4
    overspeed: float = -1.0
    overspeed_limit: float = 20.0  # rad/s
    overeffort: float = -1.0
    contact_threshold: float = 1.0  # N, a body "touches" above this net force
    scale_by_dt: bool = True  # Isaac Lab convention: reward per second x policy dt
    # Clip each step's total at 0 (legged_gym's only_positive_rewards): with a net-negative step
    # reward and no termination penalty, ending the episode early pays, and a slow CPU run learns that.
    only_positive: bool = False

    def weights(self) -> dict[str, float]:
        return {n: getattr(self, n) for n in REWARD_TERMS}


@dataclass
class TerminationConfig:
    episode_s: float = 10.0
    pelvis_ori: bool = True
    pelvis_ori_threshold: float = 0.8  # |g_z(ref) - g_z(robot)| in the pelvis frame
    pelvis_height: bool = True
    pelvis_height_threshold: float = 0.25  # m
    ee_height: bool = True
    ee_height_threshold: float = 0.5  # m (paper; BeyondMimic uses 0.25)


@dataclass
class DomainRandConfig:
    enabled: bool = True
    static_friction: tuple[float, float] = (0.3, 1.6)
    dynamic_friction: tuple[float, float] = (0.3, 1.2)
    restitution: tuple[float, float] = (0.0, 0.5)
    joint_offset: tuple[float, float] = (-0.01, 0.01)  # rad, calibration error of the default pose
    torso_com_x: tuple[float, float] = (-0.025, 0.025)
    torso_com_y: tuple[float, float] = (-0.05, 0.05)
    torso_com_z: tuple[float, float] = (-0.05, 0.05)
    push: bool = True
    push_interval_s: tuple[float, float] = (1.0, 3.0)
    # Velocity kicks (BeyondMimic): x, y, z m/s; roll, pitch, yaw rad/s.
    push_vel: tuple[float, ...] = (0.5, 0.5, 0.2, 0.52, 0.52, 0.78)
    # Curriculum: every randomised value and the reset noise are scaled by a factor that starts at
    # ``curriculum_start`` (0: nominal physics, no pushes, reset on the reference) and rises by
    # 1/``curriculum_iterations`` per iteration while the mean episode lasts >= ``curriculum_hold_below`` of the
    # maximum. A pretrained policy that falls within ~2 s under full DR learns little from its episodes.
    curriculum: bool = False
    curriculum_start: float = 0.0
    curriculum_iterations: int = 1000
    curriculum_hold_below: float = 0.3


@dataclass
class ResetConfig:
    """Reference state initialisation noise (BeyondMimic)."""

    pos_xy: float = 0.05
    pos_z: float = 0.01
    rot_rp: float = 0.1
    rot_yaw: float = 0.2
    vel: tuple[float, ...] = (0.5, 0.5, 0.2, 0.52, 0.52, 0.78)
    joint_pos: float = 0.1


@dataclass
class SamplingConfig:
    """Adaptive start sampling: failure EMA per 1-s bin of the whole library (BeyondMimic)."""

    mode: str = "adaptive"  # adaptive | uniform | start
    bin_s: float = 1.0
    ema: float = 0.001
    uniform_ratio: float = 0.1


@dataclass
class AssistConfig:
    """Training crutch: PD forces pulling the pelvis and the torso toward their reference positions
    (two points also hold the orientation, through a lever arm rather than a stiff torque that a
    50 Hz update cannot keep stable), times a factor that fades during training (none at deployment).

    On two CPU cores PPO sees ~1e7 samples, not the paper's 1e10; unassisted, every episode ends in a
    fall within ~0.7 s and the policy learns almost nothing about tracking. Supported, it learns the
    motions first and balance as the support fades: linearly to zero over ``decay_iterations``,
    pausing while the mean episode is shorter than ``hold_below`` of the maximum (the policy has to
    catch up first); under ``off_below`` it is switched off for good.
    """

    enabled: bool = False
    start: float = 1.0
    kp_pelvis: float = 2000.0  # N/m
    kd_pelvis: float = 200.0  # N s/m
    kp_torso: float = 1000.0  # N/m, horizontal only
    kd_torso: float = 100.0  # N s/m
    decay_iterations: int = 1500
    hold_below: float = 0.1
    off_below: float = 0.02


@dataclass
class EnvConfig:
    num_envs: int = 256
    sim: SimConfig = field(default_factory=SimConfig)
    obs: ObsConfig = field(default_factory=ObsConfig)
    rewards: RewardConfig = field(default_factory=RewardConfig)
    terminations: TerminationConfig = field(default_factory=TerminationConfig)
    dr: DomainRandConfig = field(default_factory=DomainRandConfig)
    reset: ResetConfig = field(default_factory=ResetConfig)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    assist: AssistConfig = field(default_factory=AssistConfig)
    action_clip: float = 100.0
    # Gain of the reference arm angles (shoulders, elbows, wrists; offsets from the default pose) added to
    # the policy's arm targets: the policy learns a residual and balance with its arms where the reference
    # puts them. 0 is the paper (targets = default + scale * action). The exported ONNX adds the same term
    # from its own observation (ref_joint_pos of frame t), so its output stays a full action.
    arm_feedforward: float = 0.0
    # The same for the other joints (legs and waist): with both at 1 the policy is a residual on the whole
    # reference pose, which makes locomotion learnable with a CPU's sample budget.
    body_feedforward: float = 0.0
    # "hybrid": the policy is a residual on the locomotion-backed controller (textop.tracker.residual): targets =
    # hybrid targets + residual_scale * ACTION_SCALE * action. "none": the paper (default + ACTION_SCALE * action).
    base: str = "none"
    residual_scale: float = 0.25
    # The hybrid controller a "hybrid" base runs (its prior, gains, tolerances): recorded in the run's config.json,
    # so ``textop track export`` rebuilds the base this run was trained on, not the current default.
    hybrid: HybridConfig = field(default_factory=HybridConfig)

    def __post_init__(self):
        from textop.config import ConfigError

        if self.obs.actor not in ("tracker", "wbt"):
            raise ConfigError(f"env.obs.actor must be 'tracker' or 'wbt', got {self.obs.actor!r}")
        if self.obs.actor == "wbt" and (self.base != "none" or self.arm_feedforward or self.body_feedforward
                                        or self.obs.privileged_actor):  # fmt: skip
            raise ConfigError("env.obs.actor 'wbt' maps actions by the wbt rule alone: no base, feed-forward or "
                              "privileged actor")
        if self.base not in ("none", "hybrid"):
            raise ConfigError(f"env.base must be 'none' or 'hybrid', got {self.base!r}")
        if self.base != "none" and (self.arm_feedforward or self.body_feedforward):
            raise ConfigError("env.base 'hybrid' already places the joints; set arm/body_feedforward to 0")


@dataclass
class PPOConfig:
    actor_hidden: tuple[int, ...] = (2048, 1024, 512)
    critic_hidden: tuple[int, ...] = (2048, 1024, 512)
    activation: str = "elu"
    init_std: float = 1.0
    steps_per_env: int = 24
    learning_rate: float = 1.0e-3
    num_mini_batches: int = 4
    num_learning_epochs: int = 5
    clip_param: float = 0.2
    entropy_coef: float = 0.005
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    max_grad_norm: float = 1.0
    desired_kl: float = 0.01
    schedule: str = "adaptive"
    # Iterations at the start of a run during which only the critic learns (the actor is put back after each
    # update): a bootstrapped actor is already good, and a random critic's advantages would undo it.
    critic_warmup: int = 0
    # "wbt": a new run's actor starts as holosoma's whole-body tracking policy (its MLP and frozen input
    # normaliser, textop.tracker.wbt_export); "": random weights.
    actor_init: str = ""
    zero_init_actor: bool = False  # output layer at zero: a residual starts at exactly its base controller
    # A wbt actor's appended anchor input (env.obs.wbt_anchor): its first-layer weights start at zero and each
    # update moves them this many times as far as Adam would. At the fine-tuning's small learning rate they reached
    # only ~1 in input units after 2.5e7 samples (docs/wbt_finetune.md), while the pretrained weights need no more.
    anchor_lr_scale: float = 1.0


@dataclass
class TrackerConfig:
    """A tracker run: env, PPO and the loop around them (``config.json`` of a run folder)."""

    preset: str = "paper"
    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    max_iterations: int = 50_000
    save_interval: int = 50  # iterations between checkpoints
    save_every_s: float = 0.0  # also checkpoint when this much training time passed since the last one (0: off)
    keep_checkpoints: int = 3
    seed: int = 0
    torch_threads: int = 1
    device: str = "cpu"

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _paper() -> TrackerConfig:
    """8192 envs, [2048,1024,512]: the paper's appendix."""
    cfg = TrackerConfig(preset="paper")
    cfg.env.num_envs = 8192
    cfg.torch_threads = 8
    return cfg


def _cpu() -> TrackerConfig:
    """192 envs, [512,256,128] (BeyondMimic's size): trains on 2 cores."""
    cfg = TrackerConfig(preset="cpu", max_iterations=100_000, save_interval=25)
    cfg.env.num_envs = 192
    cfg.ppo.actor_hidden = (512, 256, 128)
    cfg.ppo.critic_hidden = (512, 256, 128)
    cfg.ppo.init_std = 0.5  # action-rate penalty grows with std^2; 1.0 swamps the tracking terms
    cfg.env.rewards.only_positive = True
    cfg.env.assist.enabled = True
    # Small batches (192 envs x 24 steps) and std 0.5: the adaptive KL schedule pins the rate at
    # its 1e-5 floor from the first update, so the cpu preset uses a fixed rate.
    cfg.ppo.schedule = "fixed"
    cfg.ppo.learning_rate = 3.0e-4
    cfg.torch_threads = 2  # the update runs while the physics threads wait
    return cfg


def _filter() -> TrackerConfig:
    """The paper's data-filtering tracker: privileged observations, no DR, relaxed terminations (no
    end-effector or pelvis height deviation)."""
    cfg = _cpu()
    cfg.preset = "filter"
    cfg.env.obs.privileged_actor = True
    cfg.env.obs.noise = False
    cfg.env.dr.enabled = False
    cfg.env.terminations.pelvis_height = False
    cfg.env.terminations.ee_height = False
    cfg.env.assist.enabled = False
    return cfg


def bootstrap_residual(cfg: TrackerConfig) -> TrackerConfig:
    """Make ``cfg`` a residual run on the hybrid controller (``textop track train --bootstrap residual``): the
    base balances and walks from the first step, so no assist; small exploration noise (the base falls under
    large leg perturbations); critic warm-up before the actor moves."""
    cfg.env.base = "hybrid"
    cfg.env.assist.enabled = False
    cfg.env.arm_feedforward = cfg.env.body_feedforward = 0.0
    cfg.ppo.zero_init_actor = True
    cfg.ppo.init_std = 0.3
    cfg.ppo.critic_warmup = 20
    return cfg


def finetune_wbt(cfg: TrackerConfig) -> TrackerConfig:
    """Make ``cfg`` a run fine-tuned from holosoma's whole-body tracking policy (``textop track train --init-from
    wbt``): its actor (154-d input, 512-256-128 ELU) and action rule; the policy already balances and follows
    whole-body references, so no assist; small exploration noise (std 0.08 action units = 6-44 mrad, wbt's actions
    are scaled by 0.25 effort/kp) and no entropy bonus, which would widen it; a fixed rate of 1e-4 (the adaptive KL
    schedule, with the KL summed over 29 dims of std 0.08, fell to its 1e-5 floor in the first update, which also
    starves the fresh critic that shares the optimiser; PPO's ratio clip already bounds each update's move to a
    fraction of the small std); the critic warmed up with the actor frozen; a checkpoint every 3 minutes at most."""
    cfg.env.obs.actor = "wbt"
    cfg.env.obs.wbt_anchor = True
    cfg.env.base = "none"
    cfg.env.arm_feedforward = cfg.env.body_feedforward = 0.0
    cfg.env.obs.privileged_actor = False
    cfg.env.assist.enabled = False
    cfg.ppo.actor_init = "wbt"
    cfg.ppo.actor_hidden = (512, 256, 128)
    cfg.ppo.activation = "elu"
    cfg.ppo.init_std = 0.08
    cfg.ppo.entropy_coef = 0.0
    cfg.ppo.schedule = "fixed"
    cfg.ppo.learning_rate = 1.0e-4
    cfg.ppo.critic_warmup = 30
    cfg.ppo.zero_init_actor = False
    cfg.save_every_s = 180.0
    return cfg


PRESETS = Presets("tracker", paper=_paper, cpu=_cpu, filter=_filter)


def preset(name: str) -> TrackerConfig:
    return PRESETS.get(name)


def config_from_dict(data: dict) -> TrackerConfig:
    """Inverse of ``TrackerConfig.to_dict`` (a run folder's config.json); unknown keys raise."""
    return from_dict(TrackerConfig, data)

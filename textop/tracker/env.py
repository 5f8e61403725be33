"""Batched G1 motion-tracking env (the paper's tables) on C MuJoCo, with rsl-rl's VecEnv interface.

Numpy inside (float64, as MuJoCo gives it), torch TensorDicts at the boundary. Reference frame
convention (Isaac Lab order): the observation at step t shows reference frames t..t+4; the action
moves the robot toward frame t+1; rewards and terminations compare the new state with frame t+1.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict

from textop.control import observations as O
from textop.control import wbt as W
from textop.geometry import quat_from_euler, quat_mul, quat_rotate_inverse
from textop.robot import (
    ACTION_SCALE,
    ARM_JOINTS,
    DAMPING,
    DEFAULT_DOF_POS,
    EFFORT_LIMIT,
    END_EFFECTORS,
    FEET_BODIES,
    KEY_BODIES,
    NUM_DOF,
    STIFFNESS,
    body_index,
    joint_limits,
)  # fmt: skip
from textop.tracker import terms as T
from textop.tracker.config import EnvConfig
from textop.tracker.motion_lib import AdaptiveSampler, MotionLibrary
from textop.tracker.rewards import REWARD_TERMS, RewardInputs, reward_terms
from textop.tracker.sim import BatchSim

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ObsLayout:
    """Names and sizes of the observation terms, in order (exported into the ONNX metadata)."""

    actor: tuple[tuple[str, int], ...]
    critic: tuple[tuple[str, int], ...]

    @property
    def actor_dim(self) -> int:
        return sum(d for _, d in self.actor)

    @property
    def critic_dim(self) -> int:
        return sum(d for _, d in self.critic)


def obs_layout(future_steps: int = 5, num_key_bodies: int = len(KEY_BODIES), privileged_actor: bool = False,
               actor: str = "tracker", wbt_anchor: bool = False) -> ObsLayout:  # fmt: skip
    """Names and sizes from the observation table (textop.control.observations), or, with ``actor="wbt"``, the
    actor terms of the wbt contract (textop.control.wbt.OBS_TERMS, then its anchor error with ``wbt_anchor``)."""
    critic = O.layout(O.CRITIC_TERMS, future_steps, num_key_bodies)
    if actor == "wbt":
        return ObsLayout(W.actor_terms(wbt_anchor), critic)
    actor_terms = critic if privileged_actor else O.layout(O.ACTOR_TERMS, future_steps, num_key_bodies)
    return ObsLayout(actor_terms, critic)


def wbt_noise_scale(obs_config) -> np.ndarray:
    """(154 [+2],) half-width of the training noise on the wbt actor input: the tracker's ranges for the same
    quantities (gyro, joints, reference orientation); none on the last action, the reference command and the
    anchor error (a real robot without a position estimate feeds it 0, not a noisy value)."""
    fields = {"base_ang_vel": "noise_ang_vel", "dof_pos": "noise_joint_pos", "dof_vel": "noise_joint_vel",
              "motion_ref_ori_b": "noise_anchor_ori"}  # fmt: skip
    return np.concatenate([np.full(w, getattr(obs_config, fields[n]) if n in fields else 0.0)
                           for n, w in W.actor_terms(obs_config.wbt_anchor)])  # fmt: skip


def feedforward_gain(arm: float, body: float = 0.0) -> np.ndarray:
    """(29,) gain, in policy units per radian, of the reference offset q_ref - default added to the action:
    ``arm`` on shoulders, elbows and wrists, ``body`` on legs and waist."""
    return np.where(ARM_JOINTS, arm, body) / ACTION_SCALE


def feedforward_action(ref_dof_pos: np.ndarray, arm: float, body: float = 0.0) -> np.ndarray:
    """Action (in policy units) that puts the targets at the reference: (q_ref - default) / scale times
    ``arm`` on the arm joints, ``body`` on the others (the exported policy computes the same in its graph)."""
    return (ref_dof_pos - DEFAULT_DOF_POS) * feedforward_gain(arm, body)


def restitution_to_dampratio(e: np.ndarray) -> np.ndarray:
    """MuJoCo has no restitution; a damped contact spring with ratio z bounces back with
    e = exp(-z*pi/sqrt(1-z^2)), so z = -ln e / sqrt(pi^2 + ln^2 e) (e=0 -> critically damped)."""
    e = np.clip(np.asarray(e, dtype=float), 1e-6, 1.0)
    le = np.log(e)
    return np.where(e <= 1e-6, 1.0, -le / np.sqrt(np.pi**2 + le**2))


class TrackingEnv:
    """N G1 robots each following a reference clip from a MotionLibrary."""

    def __init__(self, cfg: EnvConfig, library: MotionLibrary, seed: int = 0, device: str = "cpu"):
        self.cfg = cfg
        self.lib = library
        self.num_envs = n = cfg.num_envs
        self.num_actions = NUM_DOF
        self.device = device
        self.dt = cfg.sim.policy_dt
        if abs(library.fps * self.dt - 1.0) > 1e-6:
            raise ValueError(f"library at {library.fps} Hz but the policy runs at {1 / self.dt} Hz")
        self.max_episode_length = int(round(cfg.terminations.episode_s / self.dt))
        self.rng = np.random.default_rng(seed)
        self.sim = BatchSim(n, cfg.sim)
        self.sampler = AdaptiveSampler(library, cfg.sampling.mode, cfg.sampling.bin_s, cfg.sampling.ema,
                                       cfg.sampling.uniform_ratio)  # fmt: skip
        self.layout = obs_layout(cfg.obs.future_steps, privileged_actor=cfg.obs.privileged_actor, actor=cfg.obs.actor,
                                 wbt_anchor=cfg.obs.wbt_anchor)
        self.wbt = cfg.obs.actor == "wbt"
        self.wbt_memory = np.zeros((n, W.MEMORY_DIM))  # per robot: last action, lagged reference, start yaws
        self.key_idx = body_index(KEY_BODIES)
        self.anchor_idx = int(body_index([cfg.obs.anchor_body])[0])
        self.ee_idx = body_index(END_EFFECTORS)
        self.feet_idx = body_index(FEET_BODIES)
        self.soft_limits = joint_limits(soft=True)
        # Domain-randomisation handles: robot geoms and the torso body in every per-env model.
        m = self.sim.base_model
        self._robot_geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] > 0 and
                                      (m.geom_contype[g] or m.geom_conaffinity[g])])  # fmt: skip
        self._torso_id = m.body("torso_link").id
        self._nominal = {"friction": m.geom_friction.copy(), "solref": m.geom_solref.copy(),
                         "ipos": m.body_ipos.copy()}  # fmt: skip
        self.dr_values = {k: np.zeros(n) for k in ("static_friction", "dynamic_friction", "restitution")}
        self.dr_values["torso_com"] = np.zeros((n, 3))
        # Per-env episode state.
        self.clip = np.zeros(n, dtype=np.int64)
        self.frame = np.zeros(n, dtype=np.int64)
        self.episode_length = np.zeros(n, dtype=np.int64)
        self.action = np.zeros((n, NUM_DOF))
        self.last_action = np.zeros((n, NUM_DOF))
        self.default_pos = np.tile(DEFAULT_DOF_POS, (n, 1))
        self.push_timer = np.zeros(n)
        self.last_foot_contact = np.zeros((n, 2), dtype=bool)
        self.episode_sums = {k: np.zeros(n) for k in REWARD_TERMS}
        self.episode_return = np.zeros(n)
        self.assist = cfg.assist.start if cfg.assist.enabled else 0.0
        self.dr_scale = cfg.dr.curriculum_start if cfg.dr.curriculum else 1.0
        self.auto_reset = True  # False: done envs keep running (evaluation decides what to do)
        self.base = None
        if cfg.base == "hybrid":
            from textop.tracker.residual import HybridBase

            self.base = HybridBase(n, cfg.hybrid)
        self.reset(np.arange(n))
        self._obs = self.compute_observations()

    # --- rsl-rl VecEnv ------------------------------------------------------------------------------
    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.from_numpy(self.episode_length)

    @episode_length_buf.setter
    def episode_length_buf(self, value) -> None:
        self.episode_length[:] = np.asarray(value)

    def get_observations(self) -> TensorDict:
        return self._obs

    def observe(self) -> TensorDict:
        """Recompute the stored observations (after placing envs by hand with ``reset``)."""
        self._obs = self.compute_observations()
        return self._obs

    def step(self, actions: torch.Tensor):
        a = np.clip(np.asarray(actions.detach().cpu(), dtype=np.float64), -self.cfg.action_clip, self.cfg.action_clip)
        if self.wbt:
            return self._advance_wbt(a)
        if self.base is not None:
            return self._advance(a, self.base.targets(self) + self.cfg.residual_scale * ACTION_SCALE * a)
        if self.cfg.arm_feedforward or self.cfg.body_feedforward:
            ref_q = self.lib.dof_pos[self.lib.rows(self.clip, self.frame)].astype(np.float64)
            a = a + feedforward_action(ref_q, self.cfg.arm_feedforward, self.cfg.body_feedforward)
        return self._advance(a, self.default_pos + ACTION_SCALE * a)

    def _advance_wbt(self, a: np.ndarray):
        """wbt's action rule (clip, default + a * scale, on this robot's randomised default pose) and its memory:
        the frame the robots move toward now is what the policy sees as its reference at the next tick."""
        a = np.clip(a, -W.ACTION_CLIP, W.ACTION_CLIP)
        ref = self.lib.frame(self.lib.rows(self.clip, self.frame))
        self.wbt_memory = W.advance_memory(a, ref["body_quat"][:, 0], ref["dof_pos"], ref["dof_vel"], self.wbt_memory)
        return self._advance(a, W.action_targets(a) + (self.default_pos - W.WBT_DEFAULT_DOF_POS))

    def _reset_wbt_memory(self, ids: np.ndarray, clip: np.ndarray, frame: np.ndarray) -> None:
        """The deploy side's first-tick memory (``initial_memory``) for robots just placed on their reference."""
        q = self.sim.qpos[ids]
        ref = self.lib.frame(self.lib.rows(clip, frame))
        self.wbt_memory[ids] = W.initial_memory(q[:, 3:7], q[:, 7:], ref["body_quat"][:, 0], ref["dof_pos"],
                                                ref["dof_vel"])  # fmt: skip

    def wbt_observation(self, s) -> np.ndarray:
        """(N, 154 [+2]) the wbt actor input, by the deploy contract's own functions (no noise); the anchor error is
        taken against the frame the next action moves toward (the runtime's window frame 0)."""
        anchor = None
        if self.cfg.obs.wbt_anchor:
            ref_pos = self.lib.frame(self.lib.rows(self.clip, self.frame))["body_pos"][:, 0]
            anchor = W.anchor_error(s.root_quat, s.root_pos, ref_pos)
        return W.memory_observation(s.dof_pos, s.dof_vel, s.root_quat, T.obs_base_ang_vel(s.root_quat, s.root_ang_vel),
                                    self.wbt_memory, anchor)  # fmt: skip

    def step_targets(self, targets: np.ndarray):
        """Step with joint position targets (N,29) from another controller (evaluation of the hybrid); the
        action the rewards see is the equivalent policy action."""
        targets = np.asarray(targets, dtype=np.float64)
        return self._advance((targets - self.default_pos) / ACTION_SCALE, targets)

    def _advance(self, a: np.ndarray, target: np.ndarray):
        self.action = a
        self.sim.step(target, self.assist_wrench() if self.assist > 0 else None)
        self.frame += 1
        self.episode_length += 1
        s = self.sim.read()
        ref = self.lib.frame(self.lib.rows(self.clip, self.frame))
        rew_terms = self.reward_terms(s, ref, target)
        reward = self.combine_rewards(rew_terms)
        terminated = self.terminations(s, ref)
        time_out = (self.episode_length >= self.max_episode_length) | (
            self.frame >= self.lib.clip_length[self.clip] - 1
        )
        time_out &= ~terminated
        done = terminated | time_out
        if self.cfg.sampling.mode == "adaptive":
            self.sampler.record(self.clip[terminated], self.frame[terminated])
            self.sampler.update()
        for k, v in rew_terms.items():
            self.episode_sums[k] += v
        self.episode_return += reward
        self.last_action = a
        self.last_foot_contact = s.foot_force > self.cfg.rewards.contact_threshold
        self._push(~done)
        ids = np.flatnonzero(done)
        episodes: dict[str, np.ndarray] = {}
        if len(ids):
            episodes = {
                "return": self.episode_return[ids].copy(),
                "length": self.episode_length[ids].copy(),
                "success": time_out[ids].copy(),
                **{f"rew_{k}": self.episode_sums[k][ids] / np.maximum(self.episode_length[ids], 1) for k in
                   REWARD_TERMS},
            }  # fmt: skip
            if self.auto_reset:
                self.reset(ids)
        self._obs = self.compute_observations()
        extras = {"time_outs": torch.from_numpy(time_out), "episodes": episodes}
        return (self._obs, torch.from_numpy(reward.astype(np.float32)), torch.from_numpy(done), extras)

    # --- training assist -------------------------------------------------------------------------------
    def assist_wrench(self) -> np.ndarray:
        """World-frame forces (N, nbody, 6) toward the reference frame being moved to, times ``assist``."""
        ac, st = self.cfg.assist, self.sim.read()
        ref = self.lib.frame(self.lib.rows(self.clip, self.frame + 1))
        p, t = self.anchor_idx, self._torso_id - 1  # body arrays skip MuJoCo's world body
        xfrc = np.zeros((self.num_envs, self.sim.base_model.nbody, 6))
        xfrc[:, p + 1, :3] = (ac.kp_pelvis * (ref["body_pos"][:, p] - st.body_pos[:, p])
                              - ac.kd_pelvis * st.body_lin_vel[:, p])  # fmt: skip
        xfrc[:, t + 1, :2] = (ac.kp_torso * (ref["body_pos"][:, t, :2] - st.body_pos[:, t, :2])
                              - ac.kd_torso * st.body_lin_vel[:, t, :2])  # fmt: skip
        return self.assist * xfrc

    def update_assist(self, mean_episode_length: float) -> float:
        """One curriculum step (per PPO iteration) from the recent mean episode length; returns the factor."""
        ac = self.cfg.assist
        if self.assist <= 0.0:
            return 0.0
        if mean_episode_length / self.max_episode_length >= ac.hold_below:
            self.assist = max(0.0, self.assist - ac.start / max(1, ac.decay_iterations))
        if self.assist < ac.off_below:
            self.assist = 0.0
        return self.assist

    def update_dr_scale(self, mean_episode_length: float) -> float:
        """One DR-curriculum step (per PPO iteration): widen while episodes last long enough; returns the factor."""
        dr = self.cfg.dr
        long_enough = mean_episode_length / self.max_episode_length >= dr.curriculum_hold_below
        if dr.curriculum and self.dr_scale < 1.0 and long_enough:
            self.dr_scale = min(1.0, self.dr_scale + 1.0 / max(1, dr.curriculum_iterations))
        return self.dr_scale

    # --- resets, DR, pushes -------------------------------------------------------------------------
    def reset(self, ids: np.ndarray, clip: np.ndarray | None = None, frame: np.ndarray | None = None) -> None:
        """Reference state initialisation at adaptively sampled (or given) start frames + BeyondMimic noise."""
        ids = np.asarray(ids, dtype=np.int64)
        n = len(ids)
        if n == 0:
            return
        rc, rng = self.cfg.reset, self.rng
        k = self.dr_scale  # reset noise grows with the DR curriculum
        if clip is None:
            clip, frame = self.sampler.sample(n, rng)
        clip = np.asarray(clip, dtype=np.int64)
        frame = np.zeros(n, dtype=np.int64) if frame is None else np.asarray(frame, dtype=np.int64)
        self.clip[ids], self.frame[ids] = clip, frame
        ref = self.lib.frame(self.lib.rows(clip, frame))
        pos = ref["body_pos"][:, 0] + k * rng.uniform(-1, 1, (n, 3)) * [rc.pos_xy, rc.pos_xy, rc.pos_z]
        rpy = k * rng.uniform(-1, 1, (n, 3)) * [rc.rot_rp, rc.rot_rp, rc.rot_yaw]
        quat = quat_mul(quat_from_euler(rpy[:, 0], rpy[:, 1], rpy[:, 2]), ref["body_quat"][:, 0])
        vel = k * rng.uniform(-1, 1, (n, 6)) * np.asarray(rc.vel)
        lin = ref["body_lin_vel"][:, 0] + vel[:, :3]
        ang = ref["body_ang_vel"][:, 0] + vel[:, 3:]
        dof = np.clip(ref["dof_pos"] + k * rng.uniform(-rc.joint_pos, rc.joint_pos, (n, NUM_DOF)),
                      self.soft_limits[:, 0], self.soft_limits[:, 1])  # fmt: skip
        qpos = np.concatenate([pos, quat, dof], axis=-1)
        qvel = np.concatenate([lin, quat_rotate_inverse(quat, ang), ref["dof_vel"]], axis=-1)
        self.sim.set_qpos_qvel(ids, qpos, qvel)
        self.sim.update_kinematics(ids)
        self.episode_length[ids] = 0
        self.action[ids] = 0.0
        self.last_action[ids] = 0.0
        self.last_foot_contact[ids] = False
        self.episode_return[ids] = 0.0
        for v in self.episode_sums.values():
            v[ids] = 0.0
        self._sample_push_timer(ids)
        self.randomize(ids)
        if self.wbt:
            self._reset_wbt_memory(ids, clip, frame)
        if self.base is not None:
            self.base.reset(self, ids)

    def randomize(self, ids: np.ndarray) -> None:
        """Per-env physics randomisation (the paper's DR table), resampled at every reset."""
        dr = self.cfg.dr
        n = len(ids)
        if not dr.enabled:
            self.default_pos[ids] = DEFAULT_DOF_POS
            return
        rng, k = self.rng, self.dr_scale
        nominal = float(self._nominal["friction"][self._robot_geoms, 0].min())
        # Each value is drawn from its range, then moved toward nominal physics by the curriculum's factor.
        toward = lambda lo_hi, centre, size: centre + k * (rng.uniform(*lo_hi, size) - centre)  # noqa: E731
        static = toward(dr.static_friction, nominal, n)
        dynamic = toward(dr.dynamic_friction, nominal, n)
        rest = toward(dr.restitution, 0.0, n)
        com = np.stack([toward(dr.torso_com_x, 0.0, n), toward(dr.torso_com_y, 0.0, n),
                        toward(dr.torso_com_z, 0.0, n)], axis=-1)  # fmt: skip
        self.default_pos[ids] = DEFAULT_DOF_POS + toward(dr.joint_offset, 0.0, (n, NUM_DOF))
        zeta = restitution_to_dampratio(rest)
        g = self._robot_geoms
        for j, i in enumerate(ids):
            m = self.sim.models[i]
            # MuJoCo's Coulomb cone has one coefficient: use the lower of static/dynamic (conservative).
            m.geom_friction[g, 0] = min(static[j], dynamic[j])
            m.geom_solref[g, 1] = zeta[j]
            m.body_ipos[self._torso_id] = self._nominal["ipos"][self._torso_id] + com[j]
        self.dr_values["static_friction"][ids] = static
        self.dr_values["dynamic_friction"][ids] = dynamic
        self.dr_values["restitution"][ids] = rest
        self.dr_values["torso_com"][ids] = com

    def _sample_push_timer(self, ids) -> None:
        lo, hi = self.cfg.dr.push_interval_s
        self.push_timer[ids] = self.rng.uniform(lo, hi, len(ids))

    def _push(self, alive: np.ndarray) -> None:
        """External pushes: add a random velocity kick to the root every U(1, 3) s."""
        if not (self.cfg.dr.enabled and self.cfg.dr.push):
            return
        self.push_timer -= self.dt
        ids = np.flatnonzero((self.push_timer <= 0) & alive)
        if len(ids) == 0:
            return
        kick = self.dr_scale * self.rng.uniform(-1, 1, (len(ids), 6)) * np.asarray(self.cfg.dr.push_vel)
        qvel = self.sim.qvel
        quat = self.sim.qpos[ids, 3:7]
        qvel[ids, :3] += kick[:, :3]
        qvel[ids, 3:6] += quat_rotate_inverse(quat, kick[:, 3:])  # free-joint angular velocity is local
        self.sim.update_kinematics(ids)
        self._sample_push_timer(ids)

    # --- terms ----------------------------------------------------------------------------------------
    def compute_observations(self, s=None) -> TensorDict:
        s = s or self.sim.read()
        oc = self.cfg.obs
        k = np.arange(oc.future_steps)
        rows = self.lib.rows(self.clip[:, None], self.frame[:, None] + k[None, :])
        ref = self.lib.frame(rows)
        a = self.anchor_idx
        inputs = O.ObsInputs(
            ref_dof_pos=ref["dof_pos"], ref_dof_vel=ref["dof_vel"], ref_anchor_pos=ref["body_pos"][:, :, a],
            ref_anchor_quat=ref["body_quat"][:, :, a], anchor_pos=s.body_pos[:, a], anchor_quat=s.body_quat[:, a],
            root_quat=s.root_quat, root_lin_vel_w=s.root_lin_vel, root_ang_vel_w=s.root_ang_vel, dof_pos=s.dof_pos,
            dof_vel=s.dof_vel, default_pos=self.default_pos, last_action=self.last_action,
            key_body_pos=s.body_pos[:, self.key_idx], key_body_quat=s.body_quat[:, self.key_idx],
        )  # fmt: skip
        actor = O.observe(O.ACTOR_TERMS, inputs)
        critic = np.concatenate([actor, O.observe(O.PRIVILEGED_TERMS, inputs)], axis=-1)
        if self.wbt:
            actor = self.wbt_observation(s)
        if oc.noise:
            actor = actor + self._noise_scale * self.rng.uniform(-1, 1, actor.shape)
        if oc.privileged_actor:
            actor = critic
        data = {"actor": torch.from_numpy(actor.astype(np.float32)),
                "critic": torch.from_numpy(critic.astype(np.float32))}  # fmt: skip
        return TensorDict(data, batch_size=[self.num_envs])

    @property
    def _noise_scale(self) -> np.ndarray:
        if not hasattr(self, "_noise_vec"):
            self._noise_vec = (wbt_noise_scale(self.cfg.obs) if self.wbt else
                               O.noise_scale(O.ACTOR_TERMS, self.cfg.obs, self.cfg.obs.future_steps))  # fmt: skip
        return self._noise_vec

    def reward_terms(self, s, ref, target) -> dict[str, np.ndarray]:
        """Un-weighted value of every reward row (textop.tracker.rewards) at the new state vs reference frame t+1."""
        rc = self.cfg.rewards
        a, key = self.anchor_idx, self.key_idx
        tpos, tquat = T.relative_body_targets(s.body_pos[:, a], s.body_quat[:, a], ref["body_pos"][:, a],
                                              ref["body_quat"][:, a], ref["body_pos"][:, key],
                                              ref["body_quat"][:, key])  # fmt: skip
        inputs = RewardInputs(
            anchor_pos=s.body_pos[:, a], anchor_quat=s.body_quat[:, a], ref_anchor_pos=ref["body_pos"][:, a],
            ref_anchor_quat=ref["body_quat"][:, a], body_pos=s.body_pos[:, key], body_quat=s.body_quat[:, key],
            target_pos=tpos, target_quat=tquat, body_lin_vel=s.body_lin_vel[:, key],
            ref_body_lin_vel=ref["body_lin_vel"][:, key], body_ang_vel=s.body_ang_vel[:, key],
            ref_body_ang_vel=ref["body_ang_vel"][:, key], action=self.action, last_action=self.last_action,
            dof_pos=s.dof_pos, dof_vel=s.dof_vel, soft_limits=self.soft_limits,
            body_contact_force=s.body_contact_force, foot_lin_vel=s.body_lin_vel[:, self.feet_idx],
            foot_force=s.foot_force, foot_contact=s.foot_force > rc.contact_threshold,
            last_foot_contact=self.last_foot_contact,
            torque=T.pd_torque(target, s.dof_pos, s.dof_vel, STIFFNESS, DAMPING), effort_limit=EFFORT_LIMIT,
        )  # fmt: skip
        return reward_terms(inputs, rc)

    def combine_rewards(self, rew_terms: dict[str, np.ndarray]) -> np.ndarray:
        w = self.cfg.rewards.weights()
        total = sum(w[k] * v for k, v in rew_terms.items() if w[k] != 0.0)
        if self.cfg.rewards.only_positive:
            total = np.maximum(total, 0.0)
        return total * (self.dt if self.cfg.rewards.scale_by_dt else 1.0)

    def terminations(self, s, ref) -> np.ndarray:
        tc = self.cfg.terminations
        a = self.anchor_idx
        out = np.zeros(self.num_envs, dtype=bool)
        if tc.pelvis_ori:
            out |= T.term_pelvis_ori(s.body_quat[:, a], ref["body_quat"][:, a], tc.pelvis_ori_threshold)
        if tc.pelvis_height:
            out |= T.term_pelvis_height(s.body_pos[:, a], ref["body_pos"][:, a], tc.pelvis_height_threshold)
        if tc.ee_height:
            out |= T.term_ee_height(s.body_pos[:, self.ee_idx], ref["body_pos"][:, self.ee_idx],
                                    tc.ee_height_threshold)  # fmt: skip
        return out

    def close(self) -> None:
        self.sim.close()

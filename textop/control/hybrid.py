"""The locomotion-backed whole-body controller (``--controller hybrid``).

Legs and waist come from a pretrained G1 walking policy (textop.control.loco), commanded each tick with the
reference's own root velocity and yaw rate (in the robot's heading frame, smoothed, dead-banded, clipped to
the prior's command ranges) plus a P-correction toward the reference's root position and heading; the arms
(shoulders, elbows, wrists) follow the reference's joint angles with the G1's PD gains.

Facts this is built on (measured in our MuJoCo G1, see the model card): the prior falls within seconds when
the arms move while it observes their true state (or their target), and stays up when it sees its *own* arm
target (where it aimed them, as if it still drove them) with zero arm velocity; overriding its waist makes it
fall every time, so the waist stays with the prior.

``hybrid_step`` is written once for numpy and torch arrays (batched over N robots): the runtime calls it with
numpy and the prior's ONNX session, the export traces it with torch and the prior's weights re-embedded, so
the deploy artefact is one ONNX graph that computes exactly what this module does.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from textop.control import loco
from textop.control.arm_mass import arm_com
from textop.control.gravity import GravityFeedForward
from textop.control.memory import split_fields
from textop.geometry import quat_from_euler, quat_mul, quat_to_euler, quat_yaw, rotate_z
from textop.geometry.rotations import array_namespace, wrap_angle
from textop.robot import ARM_JOINTS, DAMPING, JOINT_NAMES, STIFFNESS
from textop.robot.state import JointCommand, ReferenceWindow, RobotState

log = logging.getLogger(__name__)

LEG_WAIST = ~ARM_JOINTS  # joints the prior drives
WAIST_PITCH = JOINT_NAMES.index("waist_pitch_joint")
WAIST_ROLL = JOINT_NAMES.index("waist_roll_joint")
SHOULDER_PITCH = np.array(["shoulder_pitch" in n for n in JOINT_NAMES], dtype=np.float64)
# Left and right shoulder pitch joints, and a (2, 29) matrix that writes a value per arm onto its shoulder roll joint.
SHOULDER_PITCHES = [JOINT_NAMES.index(f"{side}_shoulder_pitch_joint") for side in ("left", "right")]
TO_SHOULDER_ROLL = np.zeros((2, len(JOINT_NAMES)))
TO_SHOULDER_ROLL[[0, 1], [JOINT_NAMES.index(f"{side}_shoulder_roll_joint") for side in ("left", "right")]] = 1.0


@dataclass
class HybridConfig:
    prior: str = "ppo"  # ppo | fastsac (textop.control.loco.PRIORS); ppo: more robust to pushes, see the card
    window: int = 5  # reference frames observed (the velocity is taken over them)
    # Time constant of the low-pass on the reference's velocity. 0.3 (was 0.5): the 6-command script's walks start
    # sooner and cover >= 0.71 of the reference's distance on seeds 0-5 (0.64 at 0.5), same falls under kicks.
    smooth_s: float = 0.3
    # Standing starts walking when a command component reaches the deadband (m/s, rad/s) and stops once all
    # fall below half of it: a command flickering around one threshold made the robot start and stop steps.
    deadband: float = 0.08
    pos_gain: float = 1.5  # 1/s: m/s of command per m of root position error (simulation only)
    yaw_gain: float = 1.0  # 1/s: rad/s per rad of heading error
    pos_tolerance: float = 0.05  # m of position error the correction ignores (the pelvis sways while walking)
    yaw_tolerance: float = 0.05  # rad of heading error it ignores
    # ...and while the reference stands still: the standing prior turns ~0.025 rad/s by itself, and with the
    # walking tolerances it stepped to correct that every ~5 s (0.36 m of shuffling in a 120-s stand). Holding both
    # arms up it turns faster (~2.6 deg/s); at 0.25 rad the late, larger correction spun it off its feet in 3 of 11
    # ten-minute scripts (a 40-s "raise both hands"), at 0.12 in none of 12, with 0.07 m in a 120-s stand.
    stand_pos_tolerance: float = 0.15
    stand_yaw_tolerance: float = 0.12
    max_correction: float = 0.5  # m/s and rad/s: cap of the P-correction
    arm_lead: int = 1  # the arms aim at this many frames ahead (the PD lags ~20 ms)
    # What the prior observes of the arms (position; their velocity always reads 0): "prior_target", where
    # it aimed them itself as if it still drove them; "reference", the arms' actual target; "measured".
    # Measured on the 6-command script: prior_target 0 falls in 6 seeds; reference fell in 6 of 6, measured in
    # 3 of 3, each while the hand waved.
    arm_observation: str = "prior_target"
    speed_gain: float = 1.3  # feed-forward scale of the reference velocity: the prior walks ~0.8x what it is told
    # Gravity feed-forward torque on the arms (textop.control.gravity): their PD alone held a raised hand 0.16 m
    # below the reference's wrist height.
    arm_gravity: bool = True
    # Shoulder pitch targets shifted by how much more the robot's torso leans forward than the reference's (pelvis +
    # waist pitch): the prior stands 2-5 deg forward where the reference leans 5-10 deg back, and with the arms'
    # joints right the raised wrists were still 0.06-0.11 m low.
    arm_lean: bool = True
    # ...by at most this much (rad): the prior pitches its waist forward when the arms go up, the correction then
    # swings them further back, and the loop ran away to 34 deg before a fall (bench/robot.py, seed 0).
    arm_lean_max: float = 0.25
    # The same for the torso's roll (pelvis + waist roll) on the shoulder roll joints: raising one hand, the reference
    # tilts its torso ~0.1 rad away while the prior's waist stays upright, and the raised wrist stayed 0.04-0.05 m low
    # with the pitch corrected. The roll joint turns about the torso's x axis pitched by the shoulder pitch, so each
    # arm gets the tilt's projection on it (times cos of its pitch target): an arm held straight forward gets none.
    arm_roll: bool = True
    # The waist pitch joint's kp times this. At the G1's kp (28.5 N m/rad) the upper body with both arms overhead is
    # barely held against its own weight: in a standing prior the waist sagged to its 30-deg stop 1 s after the
    # arms went up and came back ~2 s later, so the raised wrists sat 0.06-0.08 m low. At 1.5x it stays within 1 deg.
    waist_pitch_gain: float = 1.5
    # The prior is told where the arms put the CoM: its gravity reading tilted by this gain times the CoM shift
    # of the measured arms from where it believes them (textop.control.arm_mass), over BALANCE_HEIGHT, capped at
    # arm_balance_max rad. Raising both hands in front it believed the CoM 5-8 cm further back than it was, the
    # pelvis pitched 10 deg forward, and a heading correction's steps walked 0.2-0.4 m. 0 turns it off. 0.6, not
    # 0.4 or 0.5: those fell 1 and 2 of bench/hybrid.py's 12 kicked runs, 0.6 none (see HYBRID_CARD.md).
    arm_balance: float = 0.6
    arm_balance_max: float = 0.15
    dt: float = 0.02

    @classmethod
    def from_dict(cls, d: dict) -> HybridConfig:
        from textop.config import from_dict

        return from_dict(cls, d)

    def __post_init__(self):
        from textop.config import ConfigError

        if self.arm_observation not in ("prior_target", "reference", "measured"):
            raise ConfigError(
                f"arm_observation must be prior_target, reference or measured, got {self.arm_observation!r}"
            )
        if not self.waist_pitch_gain > 0:
            raise ConfigError(f"waist_pitch_gain must be > 0, got {self.waist_pitch_gain}")
        if self.prior not in loco.PRIORS:
            raise ConfigError(f"unknown locomotion prior {self.prior!r}; choose from {sorted(loco.PRIORS)}")


BALANCE_HEIGHT = 0.7  # m: the standing G1's CoM height, to turn a CoM shift into a tilt

MEMORY_FIELDS = (("last_action", 29), ("phase", 2), ("standing", 1), ("velocity", 3), ("frame", 3))
MEMORY_DIM = sum(w for _, w in MEMORY_FIELDS)


def window_velocity(dyaw, ref_root_pos, ref_root_quat, dt: float):
    """(N, 3): the reference window's planar velocity (turned by ``dyaw`` into the robot's world frame) and
    yaw rate, first frame to last."""
    xp = array_namespace(dyaw)
    span = (ref_root_pos.shape[1] - 1) * dt
    travel = rotate_z(dyaw, ref_root_pos[:, -1] - ref_root_pos[:, 0])[:, :2]
    turn = wrap_angle(quat_yaw(ref_root_quat[:, -1]) - quat_yaw(ref_root_quat[:, 0]))[:, None]
    return xp.concat([travel, turn], axis=-1) / span


def initial_memory(base_quat, root_pos, ref_root_pos, ref_root_quat, dt: float = 0.02):
    """(N, MEMORY_DIM): no last action, standing, the reference window's velocity, and the transform that maps
    the reference's frame onto the robot's (heading offset and, where the position is known, planar offset).

    The velocity starts at the reference's, not at zero: a start in mid-run (a tracking window, a reset while
    walking) with the command ramping up from zero over ``smooth_s`` made the prior brake a running body."""
    xp = array_namespace(base_quat)
    n = base_quat.shape[0]
    dyaw = wrap_angle(quat_yaw(base_quat) - quat_yaw(ref_root_quat[:, 0]))
    shift = root_pos - rotate_z(dyaw, ref_root_pos[:, 0])
    zeros = base_quat[:, :1] * 0.0
    parts = [xp.zeros((n, 29), dtype=base_quat.dtype), zeros + math.pi, zeros + math.pi, zeros + 1.0,
             window_velocity(dyaw, ref_root_pos, ref_root_quat, dt), dyaw[:, None], shift[:, :2]]  # fmt: skip
    return xp.concat(parts, axis=-1)


def reset_memory(memory, reset, base_quat, root_pos, pos_known, ref_root_pos, ref_root_quat, dt: float = 0.02):
    """The memory after a possible reset, numpy or torch (the export traces it): where ``reset`` (N,1) is 1 it is
    rebuilt from this tick (``initial_memory``), taking the reference's first position for the robot's where
    ``pos_known`` (N,1) is 0 (a robot without odometry: no planar offset); elsewhere ``memory`` is kept."""
    xp = array_namespace(base_quat)
    root = root_pos * pos_known + ref_root_pos[:, 0] * (1 - pos_known)
    fresh = initial_memory(base_quat, root, ref_root_pos, ref_root_quat, dt)
    return xp.where(reset > 0.5, fresh, memory)


def split_memory(memory) -> dict:
    return split_fields(memory, MEMORY_FIELDS)


def hybrid_step(cfg: HybridConfig, policy, dof_pos, dof_vel, base_quat, base_ang_vel, root_pos, pos_known,
                ref_root_pos, ref_root_quat, ref_dof_pos, memory, command_low, command_high):  # fmt: skip
    """One 50 Hz tick for N robots -> (joint targets (N,29), command (N,3), new memory (N, MEMORY_DIM)).

    ``policy(obs (N,100)) -> (N,29)`` is the prior; ``pos_known`` (N,1) is 1 where ``root_pos`` is measured.
    """
    xp = array_namespace(dof_pos)
    m = split_memory(memory)
    dyaw, shift = m["frame"][:, 0], m["frame"][:, 1:3]
    k = ref_root_pos.shape[1]
    # The reference's current frame in the robot's world frame.
    ref_xy = rotate_z(dyaw, ref_root_pos[:, 0])[:, :2] + shift
    ref_yaw = quat_yaw(ref_root_quat[:, 0]) + dyaw
    vel_w = window_velocity(dyaw, ref_root_pos, ref_root_quat, cfg.dt)
    alpha = cfg.dt / (cfg.smooth_s + cfg.dt)
    velocity = m["velocity"] + alpha * (vel_w - m["velocity"])
    # Into the robot's heading frame, plus the P-correction toward the reference's root pose.
    yaw = quat_yaw(base_quat)
    zeros = velocity[:, :1] * 0.0
    v_b = cfg.speed_gain * rotate_z(-yaw, xp.concat([velocity[:, :2], zeros], axis=-1))[:, :2]
    err_b = rotate_z(-yaw, xp.concat([ref_xy - root_pos[:, :2], zeros], axis=-1))[:, :2] * pos_known
    still = loco.all_last(xp, xp.abs(velocity) < 0.05)
    zero = velocity[:, :1] * 0.0
    pos_tol = xp.where(still, zero + cfg.stand_pos_tolerance, zero + cfg.pos_tolerance)
    yaw_tol = xp.where(still, zero + cfg.stand_yaw_tolerance, zero + cfg.yaw_tolerance)
    err_b = _dead_zone(xp, err_b, pos_tol)
    err_yaw = _dead_zone(xp, wrap_angle(ref_yaw - yaw)[:, None], yaw_tol)
    correction = xp.clip(xp.concat([cfg.pos_gain * err_b, cfg.yaw_gain * err_yaw], axis=-1),
                         -cfg.max_correction, cfg.max_correction)  # fmt: skip
    command = xp.concat([v_b, velocity[:, 2:3]], axis=-1) + correction
    threshold = xp.where(
        m["standing"] > 0.5, velocity[:, :1] * 0.0 + cfg.deadband, velocity[:, :1] * 0.0 + cfg.deadband / 2
    )
    moving = (xp.abs(command) >= threshold).any(
        **{"axis" if xp is np else "dim": -1, "keepdims" if xp is np else "keepdim": True}
    )
    command = xp.clip(xp.where(moving, command, command * 0.0), command_low, command_high)
    phase, standing = loco.advance_gait_clock(m["phase"], m["standing"], command, cfg.dt)
    # The arms: the reference's angles, with the robot's PD gains.
    lead = min(cfg.arm_lead, k - 1)
    arm_target = ref_dof_pos[:, lead]
    if cfg.arm_lean:
        robot_lean = quat_to_euler(base_quat)[1] + dof_pos[:, WAIST_PITCH]
        lean = robot_lean - (quat_to_euler(ref_root_quat[:, lead])[1] + ref_dof_pos[:, lead, WAIST_PITCH])
        lean = xp.clip(lean, -cfg.arm_lean_max, cfg.arm_lean_max)
        pitch = xp.asarray(SHOULDER_PITCH) if xp is np else xp.as_tensor(SHOULDER_PITCH, dtype=dof_pos.dtype)
        arm_target = arm_target - lean[:, None] * pitch
    if cfg.arm_roll:
        robot_roll = quat_to_euler(base_quat)[0] + dof_pos[:, WAIST_ROLL]
        tilt = robot_roll - (quat_to_euler(ref_root_quat[:, lead])[0] + ref_dof_pos[:, lead, WAIST_ROLL])
        tilt = xp.clip(tilt, -cfg.arm_lean_max, cfg.arm_lean_max)
        to_roll = xp.asarray(TO_SHOULDER_ROLL) if xp is np else xp.as_tensor(TO_SHOULDER_ROLL, dtype=dof_pos.dtype)
        arm_target = arm_target - (tilt[:, None] * xp.cos(arm_target[:, SHOULDER_PITCHES])) @ to_roll
    arm = xp.asarray(ARM_JOINTS) if xp is np else xp.as_tensor(ARM_JOINTS)
    default = xp.asarray(loco.LOCO_DEFAULT_DOF_POS) if xp is np else xp.as_tensor(loco.LOCO_DEFAULT_DOF_POS,
                                                                                  dtype=dof_pos.dtype)  # fmt: skip
    if cfg.arm_observation == "prior_target":  # where the prior itself last aimed its arms
        seen_arm = default + loco.LOCO_ACTION_SCALE * m["last_action"]
    elif cfg.arm_observation == "reference":
        seen_arm = arm_target
    else:
        seen_arm = dof_pos
    seen_pos = xp.where(arm, seen_arm, dof_pos)
    seen_vel = xp.where(arm, dof_vel * 0.0, dof_vel)
    seen_quat = base_quat
    if cfg.arm_balance > 0:  # in the pelvis frame: lean the prior's gravity by the CoM it does not know about
        both = arm_com(xp.concat([dof_pos, seen_pos], axis=0))  # one pass for the two poses
        shift = both[: len(dof_pos)] - both[len(dof_pos) :]
        tilt = xp.clip(cfg.arm_balance * shift[:, :2] / BALANCE_HEIGHT, -cfg.arm_balance_max, cfg.arm_balance_max)
        seen_quat = quat_mul(base_quat, quat_from_euler(-tilt[:, 1], tilt[:, 0], tilt[:, 0] * 0.0))
    terms = {"actions": m["last_action"], "base_ang_vel": base_ang_vel, "command_ang_vel": command[:, 2:3],
             "command_lin_vel": command[:, :2], "cos_phase": xp.cos(phase), "dof_pos": seen_pos - default,
             "dof_vel": seen_vel, "projected_gravity": loco.projected_gravity(seen_quat),
             "sin_phase": xp.sin(phase)}  # fmt: skip
    action = xp.clip(policy(loco.loco_observation(terms)), -loco.LOCO_ACTION_CLIP, loco.LOCO_ACTION_CLIP)
    targets = xp.where(arm, arm_target, default + loco.LOCO_ACTION_SCALE * action)
    new_memory = xp.concat([action, phase, standing, velocity, m["frame"]], axis=-1)
    return targets, command, new_memory


def _dead_zone(xp, v, tolerance):
    """Shrink vectors (N, d) toward zero by ``tolerance`` (a float or (N, 1)) in norm (zero inside it)."""
    norm = xp.sqrt((v * v).sum(axis=-1, keepdims=True) if xp is np else (v * v).sum(dim=-1, keepdim=True))
    return v * xp.clip(1.0 - tolerance / (norm + 1e-9), 0.0, None)


class HybridController:
    """The runtime Controller: ``act(state, reference window) -> JointCommand`` at 50 Hz, one robot."""

    def __init__(self, config: HybridConfig | None = None, threads: int = 1):
        self.config = cfg = config or HybridConfig()
        self.policy = loco.LocoPolicy(cfg.prior, threads=threads)
        self.window = cfg.window
        self.max_speed = loco.TOP_SPEED[cfg.prior]  # m/s forward: the runtime limits the reference to it...
        self.envelope = loco.ENVELOPE[cfg.prior]  # ...and to this by direction
        self.kp, self.kd = hybrid_gains(cfg)
        self.gravity = GravityFeedForward(ARM_JOINTS) if cfg.arm_gravity else None
        self.memory = None
        self.command = np.zeros(3)
        self._lag_logged: set[int] = set()
        self._lag_seq, self._lag_ticks = None, 0

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        root, known = _root(state)
        self.memory = reset_memory(np.zeros((1, MEMORY_DIM)), np.ones((1, 1)), state.base_quat[None], root,
                                   known, ref.root_pos[None], ref.root_quat[None], self.config.dt)  # fmt: skip
        self._lag_logged.clear()

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        if self.memory is None:
            self.reset(state, ref)
        root, known = _root(state)
        targets, command, self.memory = hybrid_step(
            self.config, self.policy, state.dof_pos[None], state.dof_vel[None], state.base_quat[None],
            state.base_ang_vel[None], root, known, ref.root_pos[None],
            ref.root_quat[None], ref.dof_pos[None], self.memory, self.policy.command_low, self.policy.command_high,
        )  # fmt: skip
        self.command = command[0]
        self._note_lag(ref)
        return arm_command(targets[0], self.kp, self.kd, self.gravity, state)

    def _note_lag(self, ref: ReferenceWindow) -> None:
        """Once per command: say so when its reference moves faster than the prior can walk for 0.5 s."""
        seq = ref.seqs[0] if ref.seqs else -1
        span = (len(ref.root_pos) - 1) * self.config.dt
        speed = float(np.hypot(*(ref.root_pos[-1, :2] - ref.root_pos[0, :2]))) / span
        if seq != self._lag_seq:
            self._lag_seq, self._lag_ticks = seq, 0
        self._lag_ticks = self._lag_ticks + 1 if speed > loco.TOP_SPEED[self.config.prior] * 1.1 else 0
        if self._lag_ticks == int(0.5 / self.config.dt) and seq not in self._lag_logged:
            self._lag_logged.add(seq)
            text = ref.texts[0] if ref.texts else ""
            log.warning("command %r: the reference moves at %.2f m/s; the locomotion prior walks at most ~%.2f m/s, "
                        "so the robot lags behind it", text, speed, loco.TOP_SPEED[self.config.prior])  # fmt: skip


def _root(state: RobotState) -> tuple[np.ndarray, np.ndarray]:
    """(root_pos (1,3), pos_known (1,1)) of one robot: zeros and 0 where its base position is not measured."""
    known = state.root_pos is not None
    return (np.asarray(state.root_pos if known else np.zeros(3))[None], np.array([[float(known)]]))


def hybrid_gains(cfg: HybridConfig) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) per joint: the G1's, with the waist pitch stiffened by ``cfg.waist_pitch_gain``."""
    kp = STIFFNESS.copy()
    kp[WAIST_PITCH] *= cfg.waist_pitch_gain
    return kp, DAMPING.copy()


def arm_command(q, kp, kd, gravity: GravityFeedForward | None, state: RobotState) -> JointCommand:
    """PD on ``q`` plus, when ``gravity`` is given, the torque that holds the arms' measured pose."""
    tau = None if gravity is None else gravity.torques(state)
    return JointCommand(q=q, kp=kp.copy(), kd=kd.copy(), tau_ff=tau)


def _arm_gravity(meta: dict) -> GravityFeedForward | None:
    """Exports record whether their arms take the gravity feed-forward (older files: no)."""
    return GravityFeedForward(ARM_JOINTS) if meta.get("arm_gravity_ff") == "1" else None


def _open_export(path, threads: int, fmt: str, what: str):
    """(session, metadata) of a single-file export, refusing a file of another format."""
    from textop.onnx_io import metadata, session

    sess = session(path, threads)
    meta = metadata(sess)
    if meta.get("format") != fmt:
        raise ValueError(f"{path} is not a {what} export (format {meta.get('format')!r})")
    return sess, meta


def _top_speed(meta: dict) -> float | None:
    """The embedded prior's top walking speed (m/s); None for an export written before it was recorded."""
    return float(meta["top_speed"]) if "top_speed" in meta else None


def _envelope(meta: dict):
    """The embedded prior's speed envelope; None for an export written before it was recorded."""
    from textop.control.envelope import SpeedEnvelope

    return SpeedEnvelope.from_csv(meta["speed_envelope"]) if "speed_envelope" in meta else None


class ExportedHybridController:
    """The hybrid controller from its single-file export (``textop track export --controller hybrid``): the
    same Controller interface, onnxruntime only."""

    name = "hybrid"

    def __init__(self, path, threads: int = 1):
        self.session, meta = _open_export(path, threads, "textop-hybrid-1", "hybrid controller")
        self.window = int(meta["window"])
        self.max_speed, self.envelope = _top_speed(meta), _envelope(meta)
        self.gravity = _arm_gravity(meta)
        self.kp = np.array([float(v) for v in meta["joint_stiffness"].split(",")])
        self.kd = np.array([float(v) for v in meta["joint_damping"].split(",")])
        self.memory = np.zeros((1, int(meta["memory_dim"])))
        self._reset = True

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        self._reset = True

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        known = state.root_pos is not None
        f = lambda x: np.asarray(x, dtype=np.float64)[None]  # noqa: E731
        feeds = {"dof_pos": f(state.dof_pos), "dof_vel": f(state.dof_vel), "base_quat": f(state.base_quat),
                 "base_ang_vel": f(state.base_ang_vel), "root_pos": f(state.root_pos if known else np.zeros(3)),
                 "pos_known": np.array([[float(known)]]), "ref_root_pos": f(ref.root_pos[: self.window]),
                 "ref_root_quat": f(ref.root_quat[: self.window]), "ref_dof_pos": f(ref.dof_pos[: self.window]),
                 "memory": self.memory, "reset": np.array([[float(self._reset)]])}  # fmt: skip
        targets, self.command, self.memory = self.session.run(None, feeds)
        self._reset = False
        return arm_command(targets[0], self.kp, self.kd, self.gravity, state)


class ExportedResidualController:
    """A residual tracker's single-file export (``textop track export`` of a ``--bootstrap residual`` run): the
    hybrid controller plus the learned correction on the tracker's observation, onnxruntime only. Runs as
    ``--controller tracker``; without a measured base position the tracker's observation takes the reference's
    (as ``TrackerController``) and the hybrid's P-correction is off."""

    name = "tracker"

    def __init__(self, path, threads: int = 1):
        self.session, meta = _open_export(path, threads, "textop-residual-1", "residual tracker")
        self.window = int(meta["window"])
        self.max_speed, self.envelope = _top_speed(meta), _envelope(meta)
        if int(meta["future_steps"]) != self.window:
            raise ValueError(f"{path}: observation window {meta['future_steps']} != the hybrid's {self.window}")
        csv = lambda key: np.array([float(v) for v in meta[key].split(",")])  # noqa: E731
        self.kp, self.kd, self.default = csv("joint_stiffness"), csv("joint_damping"), csv("default_joint_pos")
        self.memory_dim = int(meta["memory_dim"])
        self.reset(None, None)

    def reset(self, state: RobotState | None, ref: ReferenceWindow | None) -> None:
        self.memory = np.zeros((1, self.memory_dim))
        self.last_action = np.zeros(29)
        self._reset = True

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        import dataclasses

        from textop.control.tracker_policy import actor_observation

        known = state.root_pos is not None
        seen = state if known else dataclasses.replace(state, root_pos=ref.root_pos[0], root_lin_vel=np.zeros(3))
        if seen.root_lin_vel is None:
            seen = dataclasses.replace(seen, root_lin_vel=np.zeros(3))
        window = ref.first(self.window)
        obs = actor_observation(window, seen, self.last_action, self.default)
        f = lambda x: np.asarray(x, dtype=np.float64)[None]  # noqa: E731
        feeds = {"dof_pos": f(state.dof_pos), "dof_vel": f(state.dof_vel), "base_quat": f(state.base_quat),
                 "base_ang_vel": f(state.base_ang_vel), "root_pos": f(seen.root_pos),
                 "pos_known": np.array([[float(known)]]), "ref_root_pos": f(window.root_pos),
                 "ref_root_quat": f(window.root_quat), "ref_dof_pos": f(window.dof_pos), "memory": self.memory,
                 "reset": np.array([[float(self._reset)]]), "obs": obs[None].astype(np.float32)}  # fmt: skip
        targets, self.command, self.memory, actions = self.session.run(None, feeds)
        self.last_action = actions[0].astype(np.float64)
        self._reset = False
        return JointCommand(q=targets[0], kp=self.kp.copy(), kd=self.kd.copy())

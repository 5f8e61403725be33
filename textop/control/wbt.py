"""The pretrained whole-body tracking policy fed our reference (``--controller wbt``).

The policy is holosoma's dance tracker (``holosoma_inference/models/wbt/ppo_g1_29dof_dancing.onnx`` in the
``holosoma-inference`` wheel, Apache-2.0, Amazon FAR). Its graph embeds one 131-s dance indexed by
``time_step``, but the actor (obs normaliser + MLP) never reads ``time_step``: fed *our* reference, it
tracks that instead. We locate the file without importing the package (its dependencies are not installed).

Contract (read from the graph, its metadata and holosoma's ``policies/wbt.py`` / ``base.py``, and checked by
tracking the file's own dance in our MuJoCo G1; see WBT_CARD.md):
- 154-d observation, terms concatenated in **alphabetical order of their names**, all scale 1 (``OBS_TERMS``);
- ``motion_ref_ori_b``: R(q_robot_torso^-1 q_ref_torso)[:, :2] flattened row by row, both torso orientations
  (torso_link, through the waist joints) with their own yaw at the start removed;
- the reference it sees is the one of the previous tick (holosoma feeds the previous call's clip output);
- joint target = default pose + clip(action, +-100) * (0.25 effort limit / kp) per joint, PD only, 50 Hz.

``wbt_step`` is written once for numpy and torch arrays (batched over N robots): the runtime runs it with
numpy and the ONNX session, the export (textop.tracker.wbt_export) traces it with torch and the actor's
weights re-embedded, so the single-file export computes what this module does.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from textop.control import holosoma
from textop.control.memory import split_fields
from textop.geometry import quat_conj, quat_mul, quat_to_matrix, quat_yaw, rotate_z, yaw_quat
from textop.geometry.rotations import array_namespace
from textop.robot import ACTION_SCALE, DAMPING, DEFAULT_DOF_POS, JOINT_NAMES, STIFFNESS
from textop.robot.state import JointCommand, ReferenceWindow, RobotState

PACKAGE, LICENSE = holosoma.PACKAGE, holosoma.LICENSE
POLICIES = {"ppo": "ppo_g1_29dof_dancing.onnx"}  # the FastSAC file falls in our sim on every clip: not offered
SOURCE = "holosoma_inference/models/wbt/" + POLICIES["ppo"]

# (name, width): the order the network was trained with, i.e. sorted by name; every scale is 1.
OBS_TERMS: tuple[tuple[str, int], ...] = (
    ("actions", 29),  # its previous clipped action
    ("base_ang_vel", 3),  # pelvis-frame gyro
    ("dof_pos", 29),  # joint position - default pose
    ("dof_vel", 29),
    ("motion_command", 58),  # reference joint positions, then reference joint velocities
    ("motion_ref_ori_b", 6),  # reference torso orientation in the robot's torso frame, 2 columns
)
OBS_DIM = sum(w for _, w in OBS_TERMS)
ACTION_CLIP = 100.0
# 0.25 * effort limit / kp per joint (holosoma's action_scales_by_effort_limit_over_p_gain; the file's
# metadata has no action_scale, so holosoma falls back to this table too, equal to ours to 1e-10).
WBT_ACTION_SCALE = ACTION_SCALE
WBT_DEFAULT_DOF_POS = DEFAULT_DOF_POS  # the knees-bent stand (holosoma's default_joint_angles)
POLICY_DT = 0.02

# pelvis -> waist_yaw_link -> waist_roll_link -> torso_link: identity body rotations, one hinge each
# (z, x, y axes); checked against MuJoCo's FK in the tests.
WAIST = ((JOINT_NAMES.index("waist_yaw_joint"), 3), (JOINT_NAMES.index("waist_roll_joint"), 1),
         (JOINT_NAMES.index("waist_pitch_joint"), 2))  # fmt: skip

# Our addition for fine-tuned runs (``env.obs.wbt_anchor``), appended after the contract's 154 with zero-initialised
# weights so the run starts as holosoma's policy: the reference pelvis's planar position relative to the robot's, in
# the robot's heading frame, clipped. Without it the policy cannot know it drifts (it walked 3 m back in a squat).
# Zero where the base position is not measured (a real robot without a position estimate).
ANCHOR_TERM = ("anchor_pos_b", 2)
ANCHOR_CLIP = 0.5  # m
# The anchor error's normaliser divisor (m). At 1 the input was ~100x smaller than the normalised contract terms,
# and after 9.5e6 samples its first-layer weights had grown to norm 0.02-0.06 against ~1.6 for the other inputs:
# the policy had not learnt to read it, and walked 3-4 m off its place in 5-s squats.
ANCHOR_DIV = 0.05


def actor_terms(anchored: bool = False) -> tuple[tuple[str, int], ...]:
    """The actor input's terms in order: the contract's, then the anchor error for a policy that reads it."""
    return OBS_TERMS + ((ANCHOR_TERM,) if anchored else ())

MEMORY_FIELDS = (("last_action", 29), ("command", 58), ("ref_torso", 4), ("yaw_offset", 2))
MEMORY_DIM = sum(w for _, w in MEMORY_FIELDS)


def wbt_dir() -> Path:
    """Folder with the WBT ONNX files inside the installed holosoma-inference wheel (not imported)."""
    return holosoma.models_dir("wbt", "the whole-body tracking policy")


def wbt_path(name: str = "ppo") -> Path:
    return holosoma.model_file(wbt_dir(), name, POLICIES, "WBT policy")


def wbt_available(name: str = "ppo") -> bool:
    return holosoma.installed(wbt_path, name)


# ---------------------------------------------------------------------------------------------- contract
def _hinge_quat(angle, axis: int):
    """(N, 4) rotation by ``angle`` (N,) about the body's x (1), y (2) or z (3) axis."""
    xp = array_namespace(angle)
    half, zero = angle * 0.5, angle * 0.0
    parts = [xp.cos(half), zero, zero, zero]
    parts[axis] = xp.sin(half)
    return xp.stack(parts, axis=-1) if xp is np else xp.stack(parts, dim=-1)


def torso_quat(base_quat, dof_pos):
    """(N, 4) wxyz world orientation of torso_link from the pelvis orientation and the waist joints."""
    q = base_quat
    for joint, axis in WAIST:
        q = quat_mul(q, _hinge_quat(dof_pos[..., joint], axis))
    return q


def remove_yaw(quat, yaw):
    """Rotate ``quat`` (N, 4) by -``yaw`` (N,) about the world z axis (yaw_quat(-yaw) * quat)."""
    return quat_mul(yaw_quat(-yaw), quat)


def ref_ori_b(robot_torso, ref_torso, layout: str = "rows"):
    """(N, 6): the first two columns of R(robot_torso^-1 ref_torso), flattened row by row
    ([R00, R01, R10, R11, R20, R21], holosoma's ``matrix[..., :2].reshape``); ``layout="columns"`` gives the
    column-major order, kept only to show by test that it is not what the network reads."""
    if layout not in ("rows", "columns"):
        raise ValueError(f"layout must be rows or columns, got {layout!r}")
    r = quat_to_matrix(quat_mul(quat_conj(robot_torso), ref_torso))[..., :2]  # (N, 3, 2)
    if layout == "columns":
        r = np.swapaxes(r, -1, -2) if array_namespace(r) is np else r.transpose(-1, -2)
    return r.reshape(*r.shape[:-2], 6)


def wbt_observation(terms: dict, order=None):
    """Concatenate the terms (each (N, width)) in the contract's order (or ``order``, for tests)."""
    spec = dict(OBS_TERMS)
    names = order or [name for name, _ in OBS_TERMS]
    parts = []
    for name in names:
        x = terms[name]
        if x.shape[-1] != spec[name]:
            raise ValueError(f"WBT observation term {name} has width {x.shape[-1]}, the contract says {spec[name]}")
        parts.append(x)
    return array_namespace(parts[0]).concat(parts, axis=-1)


def action_targets(action):
    """Joint targets (N, 29) of raw actions: default + clip(a, +-100) * per-joint scale."""
    xp = array_namespace(action)
    default, scale = WBT_DEFAULT_DOF_POS, WBT_ACTION_SCALE
    if xp is not np:
        default, scale = xp.as_tensor(default, dtype=action.dtype), xp.as_tensor(scale, dtype=action.dtype)
    return default + xp.clip(action, -ACTION_CLIP, ACTION_CLIP) * scale


def split_memory(memory) -> dict:
    return split_fields(memory, MEMORY_FIELDS)


def anchor_error(base_quat, root_pos, ref_root_pos):
    """(N, 2) reference pelvis minus robot pelvis, planar, in the robot's heading frame, clipped to +-ANCHOR_CLIP."""
    xp = array_namespace(base_quat)
    return xp.clip(rotate_z(-quat_yaw(base_quat), ref_root_pos - root_pos)[..., :2], -ANCHOR_CLIP, ANCHOR_CLIP)


def with_anchor(obs, anchor):
    """The actor input: the contract's 154, then the anchor error when the policy reads one."""
    return obs if anchor is None else array_namespace(obs).concat([obs, anchor], axis=-1)


def initial_memory(base_quat, dof_pos, ref_root_quat, ref_dof_pos, ref_dof_vel):
    """(N, MEMORY_DIM) at the start: no last action; the current reference frame as the "previous" one (what
    holosoma feeds on its first call); the yaw of both torsos, removed from then on."""
    xp = array_namespace(base_quat)
    ref_torso = torso_quat(ref_root_quat, ref_dof_pos)
    yaws = [quat_yaw(torso_quat(base_quat, dof_pos))[:, None], quat_yaw(ref_torso)[:, None]]
    return xp.concat([ref_dof_pos * 0.0, ref_dof_pos, ref_dof_vel, ref_torso, *yaws], axis=-1)


def wbt_terms(dof_pos, dof_vel, base_quat, base_ang_vel, command, ref_torso, memory, layout: str = "rows") -> dict:
    """The observation terms of one tick, given the reference ``command`` (N, 58) and torso (N, 4) it sees."""
    m = split_memory(memory)
    robot = remove_yaw(torso_quat(base_quat, dof_pos), m["yaw_offset"][:, 0])
    ref = remove_yaw(ref_torso, m["yaw_offset"][:, 1])
    xp = array_namespace(dof_pos)
    default = WBT_DEFAULT_DOF_POS if xp is np else xp.as_tensor(WBT_DEFAULT_DOF_POS, dtype=dof_pos.dtype)
    return {"actions": m["last_action"], "base_ang_vel": base_ang_vel, "dof_pos": dof_pos - default,
            "dof_vel": dof_vel, "motion_command": command,
            "motion_ref_ori_b": ref_ori_b(robot, ref, layout)}  # fmt: skip


def wbt_step(policy, dof_pos, dof_vel, base_quat, base_ang_vel, ref_root_quat, ref_dof_pos, ref_dof_vel, memory,
             lag: bool = True, order=None, layout: str = "rows", anchor=None):  # fmt: skip
    """One 50 Hz tick for N robots -> (joint targets (N, 29), clipped action (N, 29), new memory).

    ``policy(obs (N, 154)) -> (N, 29)`` is the actor; ``ref_*`` is the reference's current frame (pelvis
    orientation, joints); ``anchor`` (N, 2) (``anchor_error``) is appended for a policy that reads it.
    With ``lag`` (the contract) the policy sees the previous tick's frame from the memory;
    ``lag=False``, ``order`` and ``layout`` exist so the tests can show each part of the contract matters."""
    xp = array_namespace(dof_pos)
    m = split_memory(memory)
    command_now = xp.concat([ref_dof_pos, ref_dof_vel], axis=-1)
    torso_now = torso_quat(ref_root_quat, ref_dof_pos)
    command, ref_torso = (m["command"], m["ref_torso"]) if lag else (command_now, torso_now)
    terms = wbt_terms(dof_pos, dof_vel, base_quat, base_ang_vel, command, ref_torso, memory, layout)
    action = xp.clip(policy(with_anchor(wbt_observation(terms, order), anchor)), -ACTION_CLIP, ACTION_CLIP)
    return action_targets(action), action, advance_memory(action, ref_root_quat, ref_dof_pos, ref_dof_vel, memory)


def advance_memory(action, ref_root_quat, ref_dof_pos, ref_dof_vel, memory):
    """The memory after a tick that sent the clipped ``action`` while the reference was at the given frame: what
    the next tick sees as its (lagged) reference. The training env calls it between its physics steps."""
    xp = array_namespace(action)
    command_now = xp.concat([ref_dof_pos, ref_dof_vel], axis=-1)
    torso_now = torso_quat(ref_root_quat, ref_dof_pos)
    return xp.concat([action, command_now, torso_now, split_memory(memory)["yaw_offset"]], axis=-1)


def memory_observation(dof_pos, dof_vel, base_quat, base_ang_vel, memory, anchor=None):
    """(N, 154 [+2]) the actor's input of a tick under the contract (the memory's lagged reference): what
    ``wbt_step`` feeds the policy, for the training env, which runs the policy outside the step."""
    m = split_memory(memory)
    terms = wbt_terms(dof_pos, dof_vel, base_quat, base_ang_vel, m["command"], m["ref_torso"], memory)
    return with_anchor(wbt_observation(terms), anchor)


# ---------------------------------------------------------------------------------------------- runners
class WbtPolicy:
    """ONNX Runtime session of holosoma's WBT file: ``actions = policy(obs)`` for (N, 154) observations. Only
    the actor's output is read; ``time_step`` (the embedded dance's index) is fed 0 and changes nothing."""

    def __init__(self, name: str = "ppo", threads: int = 1, path: str | Path | None = None):
        from textop.onnx_io import metadata, session

        self.path = Path(path) if path else wbt_path(name)
        self.session = session(self.path, threads)
        self.meta = metadata(self.session)
        shapes = {i.name: i.shape for i in self.session.get_inputs()}
        if shapes.get("obs", [None])[-1] != OBS_DIM or "time_step" not in shapes:
            raise ValueError(f"{self.path}: inputs {shapes}, the contract has obs [1, {OBS_DIM}] and time_step")
        names = tuple(json.loads(self.meta["dof_names"])) if "dof_names" in self.meta else JOINT_NAMES
        if names != JOINT_NAMES:
            raise ValueError(f"{self.path}: joint order {names[:3]}... differs from the G1's")
        self.kp = np.array(json.loads(self.meta["kp"])) if "kp" in self.meta else STIFFNESS.copy()
        self.kd = np.array(json.loads(self.meta["kd"])) if "kd" in self.meta else DAMPING.copy()
        self._time_step = np.zeros((1, 1), dtype=np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        # The graph has a fixed batch of 1.
        feeds = [{"obs": obs[i : i + 1], "time_step": self._time_step} for i in range(len(obs))]
        rows = [self.session.run(["actions"], f)[0] for f in feeds]
        return np.concatenate(rows, axis=0).astype(np.float64)


def _ref_frame(ref: ReferenceWindow):
    return ref.root_quat[:1], ref.dof_pos[:1], ref.dof_vel[:1]


class WbtController:
    """The runtime Controller around holosoma's WBT policy: ``act(state, reference window) -> JointCommand``
    at 50 Hz, one robot. It reads only the window's current frame (pelvis orientation, joint positions and
    velocities) and the robot's IMU and joints, so it runs unchanged without a measured base position; having
    no position input, it drifts in the plane while it follows the pose."""

    name = "wbt"
    # No cap: the runtime's speed governor shortens only the reference's root travel, which this policy never reads
    # (measured: the same distance walked with caps of 0.6 and 0.45 m/s).
    max_speed = None
    window = 1

    def __init__(self, threads: int = 1, path: str | Path | None = None):
        self.policy = WbtPolicy(threads=threads, path=path)
        self.kp, self.kd = self.policy.kp, self.policy.kd
        self.memory = None
        self.action = np.zeros(29)

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        self.memory = initial_memory(state.base_quat[None], state.dof_pos[None], *_ref_frame(ref))

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        if self.memory is None:
            self.reset(state, ref)
        targets, action, self.memory = wbt_step(self.policy, state.dof_pos[None], state.dof_vel[None],
                                                state.base_quat[None], state.base_ang_vel[None], *_ref_frame(ref),
                                                self.memory)  # fmt: skip
        self.action = action[0]
        return JointCommand(q=targets[0], kp=self.kp.copy(), kd=self.kd.copy())


FORMAT = "textop-wbt-1"


class ExportedWbtController:
    """The wbt controller from its single-file export (``textop track export --controller wbt``): the same
    Controller interface, onnxruntime only, the observation building and action scaling inside the graph."""

    name = "wbt"
    max_speed = None

    def __init__(self, path, threads: int = 1):
        from textop.onnx_io import metadata, session

        self.session = session(path, threads)
        meta = metadata(self.session)
        if meta.get("format") != FORMAT:
            raise ValueError(f"{path} is not a wbt controller export (format {meta.get('format')!r})")
        if tuple(meta["joint_names"].split(",")) != JOINT_NAMES:
            raise ValueError(f"{path}: joint order differs from the G1's")
        csv = lambda key: np.array([float(v) for v in meta[key].split(",")])  # noqa: E731
        self.kp, self.kd = csv("joint_stiffness"), csv("joint_damping")
        self.window = int(meta["window"])
        self.anchored = "root_pos" in meta.get("inputs", "").split(",")  # a fine-tuned run that reads its drift
        self.memory = np.zeros((1, int(meta["memory_dim"])))
        self.action = np.zeros(29)
        self._reset = True

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        self._reset = True

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        f = lambda x: np.asarray(x, dtype=np.float64)  # noqa: E731
        quat, dof, vel = _ref_frame(ref)
        feeds = {"dof_pos": f(state.dof_pos)[None], "dof_vel": f(state.dof_vel)[None],
                 "base_quat": f(state.base_quat)[None], "base_ang_vel": f(state.base_ang_vel)[None],
                 "ref_root_quat": f(quat), "ref_dof_pos": f(dof), "ref_dof_vel": f(vel), "memory": self.memory,
                 "reset": np.array([[float(self._reset)]])}  # fmt: skip
        if self.anchored:  # no measured position: the robot is where its reference is (zero error)
            feeds["ref_root_pos"] = f(ref.root_pos[:1])
            feeds["root_pos"] = feeds["ref_root_pos"] if state.root_pos is None else f(state.root_pos)[None]
        targets, action, self.memory = self.session.run(None, feeds)
        self.action = action[0].astype(np.float64)
        self._reset = False
        return JointCommand(q=targets[0], kp=self.kp.copy(), kd=self.kd.copy())

"""A whole-body reference made standable before a whole-body policy follows it (used by ``--controller handover``).

The generator's bows and squats are poses a person holds, not ones the G1 can (measured by FK of the runtime's
references, session 24): a bow puts the CoM 9-13 cm in front of the ankles, near the toes; a squat holds one foot
4-9 cm off the floor for 5 s and sinks the pelvis to 0.31-0.36 m, deeper than the robot gets (0.43-0.47 m), and
holosoma's policy, which reads joint angles and the torso's orientation but no position, falls into steps: 2-3 m
of walking in a 5-s squat, forward runs at ~1 m/s in a bow.

Each reference frame is therefore solved for the closest pose (mink, differential IK warm-started from the last
tick's solution) in which
- both feet lie flat on the floor, where the reference puts them in the plane, with their own heading;
- the pelvis is at the reference's height, but not lower than ``min_pelvis_height``;
- the torso keeps the reference's orientation (the bow's lean) and the joints stay close to the reference's;
- the CoM lies over the middle of the feet, ``com_forward`` ahead plus ``com_per_drop`` per metre the pelvis is
  lowered (a squatting robot lags the depth it is given and sat back into steps), *minus* ``com_feedback`` times
  the robot's own CoM error (its CoM relative to its feet, from the joint encoders and the IMU: what a real G1
  knows too). That feedback is the balance loop the policy lacks: a robot leaning past its reference is given a
  reference leaning less.
The joint velocities the policy reads are the projected poses' finite differences.

Measured on vocabulary.tsv's 24 bow and 32 low rows, seeds 0-1, through the hand-over with the zero-shot wbt: without
the projection bows 29 % executed with 11 falls and lows 0 % (2.5 m median travel), 24 falls in the run; with it
(and the hand-over's lean threshold at 0.25) bows 83 % with 1 fall, lows 100 % with 0.13 m, 1 fall in the run.
Without the CoM feedback bows fell 11 times. A tilt of the reference torso toward the planar position error (a P-D
loop on the drift) halved squat travel but made the bows oscillate and fall (13 of 24): left out.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from textop.geometry import quat_yaw, rotate_z, yaw_quat
from textop.robot import DEFAULT_ROOT_HEIGHT, JOINT_NAMES, load_model
from textop.robot.state import JointCommand, ReferenceWindow, RobotState

FEET = ("left_ankle_roll_link", "right_ankle_roll_link")


@dataclass
class StandableConfig:
    foot_height: float = 0.035  # m: ankle_roll_link's origin above the floor, sole flat (our MuJoCo G1 standing)
    min_pelvis_height: float = 0.52  # m; the corpus's horse stances hold 0.54-0.57, the robot reached 0.43-0.47
    com_forward: float = 0.03  # m ahead of the ankles' midpoint: where the standing G1 carries its CoM
    com_per_drop: float = 0.16  # m of CoM target further ahead per m of pelvis drop (0.25 m down: +4 cm)
    com_feedback: float = 1.0  # m of CoM target moved back per m the robot's CoM is ahead of ``com_forward``
    com_feedback_cap: float = 0.08  # m
    iterations: int = 3  # IK steps per tick, warm-started (15 on the first tick after a reset)
    first_iterations: int = 15
    # Task costs: feet (position and orientation) >> CoM > pelvis height > torso orientation > joint posture.
    foot_cost: float = 10.0
    com_cost: float = 10.0
    pelvis_height_cost: float = 5.0
    torso_cost: float = 1.0
    posture_cost: float = 0.05
    dt: float = 0.02

    @classmethod
    def from_dict(cls, d: dict) -> StandableConfig:
        from textop.config import from_dict

        return from_dict(cls, d)


class StandablePose:
    """``project(root_pos, root_quat, dof_pos, robot_com)`` -> (pelvis position, pelvis quat, joints) of the closest
    standable pose. The position is the solved one: with the feet kept where the reference has them and the CoM
    over them, the pelvis of a bow sits back of the reference's, and a policy that reads its planar drift must be
    given the pelvis that goes with the pose, or it steps to put its feet where the reference's pelvis implies."""

    def __init__(self, config: StandableConfig | None = None):
        import mink

        self.config = cfg = config or StandableConfig()
        self.mink = mink
        self.model = load_model()
        self.data = mujoco.MjData(self.model)
        self.configuration = mink.Configuration(self.model)
        body = lambda name: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)  # noqa: E731
        self._feet, self._torso = [body(b) for b in FEET], body("torso_link")
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in JOINT_NAMES])
        lm = 1.0  # Levenberg-Marquardt damping per task: unreachable targets do not blow the step up
        self.feet = [mink.FrameTask(b, "body", position_cost=cfg.foot_cost, orientation_cost=cfg.foot_cost,
                                    lm_damping=lm) for b in FEET]  # fmt: skip
        self.com = mink.ComTask(cost=np.array([cfg.com_cost, cfg.com_cost, 0.0]), lm_damping=lm)
        self.torso = mink.FrameTask("torso_link", "body", position_cost=0.0, orientation_cost=cfg.torso_cost,
                                    lm_damping=lm)  # fmt: skip
        self.pelvis = mink.FrameTask("pelvis", "body", position_cost=np.array([0.0, 0.0, cfg.pelvis_height_cost]),
                                     orientation_cost=0.0, lm_damping=lm)  # fmt: skip
        self.posture = mink.PostureTask(self.model, cost=cfg.posture_cost)
        self.tasks = [*self.feet, self.com, self.torso, self.pelvis, self.posture]
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.fresh = True

    def reset(self) -> None:
        """The next frame is solved from the reference's own pose (a new hand-over)."""
        self.fresh = True

    def _qpos(self, root_pos, root_quat, dof_pos) -> np.ndarray:
        q = np.zeros(self.model.nq)
        q[:3], q[3:7], q[self._qadr] = root_pos, root_quat, dof_pos
        return q

    def com_offset(self, base_quat, dof_pos) -> np.ndarray:
        """(3,) CoM minus the ankles' midpoint in the heading frame, from the base orientation and the joints only."""
        d = self.data
        d.qpos[:] = self._qpos(np.zeros(3), base_quat, dof_pos)
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        mid = d.xpos[self._feet].mean(axis=0)
        return rotate_z(-quat_yaw(np.asarray(base_quat)[None]), (d.subtree_com[1] - mid)[None])[0]

    def project(self, root_pos, root_quat, dof_pos, robot_com=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cfg, mink, d = self.config, self.mink, self.data
        q = self._qpos(root_pos, root_quat, dof_pos)
        d.qpos[:] = q
        mujoco.mj_kinematics(self.model, d)
        feet = []
        for task, b in zip(self.feet, self._feet, strict=True):
            pos = d.xpos[b].copy()
            pos[2] = cfg.foot_height
            heading = yaw_quat(np.array([np.arctan2(d.xmat[b][3], d.xmat[b][0])]))[0]
            task.set_target(mink.SE3(np.concatenate([heading, pos])))
            feet.append(pos)
        height = max(float(root_pos[2]), cfg.min_pelvis_height)
        offset = np.array([cfg.com_forward + cfg.com_per_drop * max(0.0, DEFAULT_ROOT_HEIGHT - height), 0.0, 0.0])
        if robot_com is not None:
            offset[0] -= np.clip(cfg.com_feedback * (robot_com[0] - cfg.com_forward), -cfg.com_feedback_cap,
                                 cfg.com_feedback_cap)  # fmt: skip
        yaw = quat_yaw(np.asarray(root_quat)[None])
        self.com.set_target((feet[0] + feet[1]) / 2 + rotate_z(yaw, offset[None])[0])
        torso = np.zeros(4)
        mujoco.mju_mat2Quat(torso, d.xmat[self._torso])
        self.torso.set_target(mink.SE3(np.concatenate([torso, d.xpos[self._torso]])))
        self.pelvis.set_target(mink.SE3(np.concatenate([root_quat, [root_pos[0], root_pos[1], height]])))
        self.posture.set_target(q)
        if self.fresh:
            self.configuration.update(q)
        for _ in range(cfg.first_iterations if self.fresh else cfg.iterations):
            v = mink.solve_ik(self.configuration, self.tasks, cfg.dt, "daqp", damping=1e-2, limits=self.limits)
            self.configuration.integrate_inplace(v, cfg.dt)
        self.fresh = False
        out = self.configuration.q
        return out[:3].copy(), out[3:7] / np.linalg.norm(out[3:7]), out[self._qadr].copy()


def project_motion(motion, config: StandableConfig | None = None, progress=None):
    """``motion`` (a Motion) with every frame replaced by its standable projection, solved in order (warm-started),
    without the robot's CoM feedback: training data shaped like what the hand-over gives the whole-body policy,
    the pelvis where the solved pose puts it."""
    from textop.motion.motion import Motion

    pose = StandablePose(config)
    root, quat, dof = np.empty_like(motion.root_pos), np.empty_like(motion.root_quat), np.empty_like(motion.dof_pos)
    for t in range(motion.num_frames):
        root[t], quat[t], dof[t] = pose.project(motion.root_pos[t], motion.root_quat[t], motion.dof_pos[t])
        if progress is not None:
            progress(t)
    return Motion(fps=motion.fps, root_pos=root, root_quat=quat, dof_pos=dof, labels=list(motion.labels),
                  source=f"standable({motion.source})")  # fmt: skip


class StandableController:
    """A Controller that hands ``inner`` (a whole-body policy reading one reference frame) the standable projection
    of each frame; its joint velocities are the projection's finite differences."""

    def __init__(self, inner, config: StandableConfig | None = None):
        self.inner = inner
        self.pose = StandablePose(config)
        self.name, self.window = inner.name, inner.window
        self._last_dof = None

    def _project(self, state: RobotState, ref: ReferenceWindow) -> ReferenceWindow:
        robot_com = self.pose.com_offset(state.base_quat, state.dof_pos)
        pos, quat, dof = self.pose.project(ref.root_pos[0], ref.root_quat[0], ref.dof_pos[0], robot_com)
        vel = ref.dof_vel[0] if self._last_dof is None else (dof - self._last_dof) / self.pose.config.dt
        self._last_dof = dof
        k = len(ref)
        return dataclasses.replace(ref, root_pos=ref.root_pos + (pos - ref.root_pos[0]),
                                   root_quat=np.repeat(quat[None], k, 0), dof_pos=np.repeat(dof[None], k, 0),
                                   dof_vel=np.repeat(vel[None], k, 0))  # fmt: skip

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        self.pose.reset()
        self._last_dof = None
        self.inner.reset(state, self._project(state, ref))

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        return self.inner.act(state, self._project(state, ref.first(self.window)))

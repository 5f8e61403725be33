"""Two controllers, one robot (``--controller handover``): the walker (the hybrid) drives while the reference walks,
turns, stands or moves its arms; the whole-body policy (wbt, or a tracker fine-tuned from it) drives while the
reference does what the walker cannot: the pelvis low (a squat), the torso bent (a bow), one leg swung (a kick), the
pelvis up (a jump). The hybrid's legs and waist belong to its walking prior, which ignores the reference's leg pose
(overriding its waist fell 12 of 12 times); the whole-body policy follows any pose but drifts in the plane and walks
worse. Neither alone executes the whole vocabulary. The whole-body policy is handed a standable projection of the
reference (textop.control.standable: feet flat, CoM over them), which it can hold without stepping.

A hand-over is decided from the reference window only (its newest frame, so it begins before the pose does, while
the window travels slower than a walk) and goes back only after the reference has looked like walking for
``hold_s`` with the robot upright. Each hand-over restarts the incoming controller from the measured state and
blends joint targets and gains linearly over ``blend_s``; during the blend both controllers run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from textop.geometry import pelvis_tilt
from textop.robot import DEFAULT_ROOT_HEIGHT, JOINT_NAMES
from textop.robot.kinematics import torso_lean
from textop.robot.state import JointCommand, ReferenceWindow, RobotState

_HIP_PITCH = [JOINT_NAMES.index("left_hip_pitch_joint"), JOINT_NAMES.index("right_hip_pitch_joint")]


@dataclass
class HandoverConfig:
    # A reference frame is whole-body when any of these holds. Generated forward and backward walks keep the pelvis
    # within ~0.05 m of standing height, lean <= ~0.25 rad (pelvis + waist) and swing the hips <= ~0.7 rad apart;
    # generated bows lean >= 0.5, squats drop 0.2-0.45 m, side kicks split the hips > 1 rad.
    height_drop: float = 0.08  # m below the standing pelvis height
    # rad of torso lean (pelvis pitch + waist pitch). 0.25 (was 0.45): handed over at 0.45 the whole-body policy
    # met a reference already ~25 deg ahead of the upright robot and overshot to ~50 deg; through the standable
    # projection bows went 71 -> 83 % executed (vocabulary.tsv's 24 bows, seeds 0-1).
    lean: float = 0.25
    # ...while the pelvis is also this far below standing (m): at 0.25 rad alone, walks starting off (0.25-0.27 rad,
    # pelvis 0.77-0.79 m) and stands after jumps (pelvis 0.8-0.95 m) were handed over, and fell; bows reach 0.25 rad
    # with the pelvis at 0.68-0.70 m.
    lean_drop: float = 0.03
    # A jump (the pelvis this far above standing, m) and a kick (this many rad between the hip pitches): off (inf)
    # by default, because the whole-body policies measured so far fell on 9 of 10 kicks and 8 of 8 jumps handed to
    # them and executed none (bench/robot.py, held-out, session 22); the walker keeps them on its feet. 0.08 and 0.9
    # are where generated jumps and side kicks start.
    height_rise: float = float("inf")
    hip_split: float = float("inf")
    # ...and only while the reference travels slower than this (m/s): generated sidesteps (paced to 0.2 m/s) and runs
    # lean past the threshold, and the walker walks them better (handed over at 0.3, sidesteps fell 8 times in 10).
    travel_speed: float = 0.15
    # The walker hands over only while the reference's torso leans at most this much more than the robot's (rad):
    # the stands the generator follows a jump with pass through a 45-65 deg stoop, and an upright robot handed such a
    # reference fell every time (8 of 12 jumps, vocabulary.tsv, seed 2); a bow is handed over from 0.25 rad.
    lean_gap: float = 0.5
    hold_s: float = 0.6  # the walker takes back after the reference has looked like walking this long...
    upright: float = 0.3  # ...and the robot's pelvis tilts less than this (rad)
    blend_s: float = 0.25  # joint targets and gains blended over this long at each hand-over
    dt: float = 0.02

    @classmethod
    def from_dict(cls, d: dict) -> HandoverConfig:
        from textop.config import from_dict

        return from_dict(cls, d)


def whole_body_frames(cfg: HandoverConfig, root_pos, root_quat, dof_pos) -> np.ndarray:
    """(n,) bool per reference frame: a pose the walker cannot take (see ``HandoverConfig``)."""
    dof = np.atleast_2d(dof_pos)
    z = np.atleast_2d(root_pos)[:, 2]
    lean = torso_lean(np.atleast_2d(root_quat), dof)
    split = np.abs(dof[:, _HIP_PITCH[0]] - dof[:, _HIP_PITCH[1]])
    return ((z < DEFAULT_ROOT_HEIGHT - cfg.height_drop) | (z > DEFAULT_ROOT_HEIGHT + cfg.height_rise)
            | ((lean > cfg.lean) & (z < DEFAULT_ROOT_HEIGHT - cfg.lean_drop)) | (split > cfg.hip_split))  # fmt: skip


class HandoverController:
    """The runtime Controller over a ``walker`` and a ``whole_body`` controller (both Controllers themselves)."""

    name = "handover"

    def __init__(self, walker, whole_body, config: HandoverConfig | None = None):
        self.walker, self.whole_body = walker, whole_body
        self.config = config or HandoverConfig()
        self.window = max(walker.window, whole_body.window)
        # The governor paces the reference by the walker, which does the travelling.
        self.max_speed = getattr(walker, "max_speed", None)
        self.envelope = getattr(walker, "envelope", None)
        self.active = self.previous = walker
        self.blend = 1.0  # progress of the current hand-over (1: done)
        self.calm_ticks = 0
        self.handovers: list[tuple[int, str]] = []  # (reference frame index, controller taking over)

    def reset(self, state: RobotState, ref: ReferenceWindow) -> None:
        self.active, self.blend, self.calm_ticks = self.walker, 1.0, 0
        self.walker.reset(state, ref)

    def _switch(self, to, state: RobotState, ref: ReferenceWindow) -> None:
        self.previous, self.active, self.blend = self.active, to, 0.0
        to.reset(state, ref)
        self.handovers.append((ref.index, "walker" if to is self.walker else "whole_body"))

    def act(self, state: RobotState, ref: ReferenceWindow) -> JointCommand:
        cfg = self.config
        span = max(len(ref) - 1, 1) * cfg.dt
        speed = float(np.hypot(*(ref.root_pos[-1, :2] - ref.root_pos[0, :2]))) / span
        wants_whole_body = speed < cfg.travel_speed and bool(
            whole_body_frames(cfg, ref.root_pos[-1], ref.root_quat[-1], ref.dof_pos[-1])[0])  # fmt: skip
        if wants_whole_body:
            self.calm_ticks = 0
            robot_lean = torso_lean(state.base_quat[None], state.dof_pos)
            gap = float((torso_lean(ref.root_quat[-1:], ref.dof_pos[-1:]) - robot_lean)[0])
            if self.active is self.walker and gap < cfg.lean_gap:
                self._switch(self.whole_body, state, ref)
        elif self.active is self.whole_body:
            self.calm_ticks += 1
            # A reference that travels is the walker's at once: a run typed after a bow set off still leaning 30-50
            # deg, the whole-body policy followed the lean through the hold and fell forward (2 of 3 seeds).
            calm = self.calm_ticks * cfg.dt >= cfg.hold_s or speed >= cfg.travel_speed
            if calm and pelvis_tilt(state.base_quat) < cfg.upright:
                self._switch(self.walker, state, ref)
        command = self.active.act(state, ref.first(self.active.window))
        if self.blend >= 1.0:
            return command
        self.blend = min(1.0, self.blend + cfg.dt / cfg.blend_s)
        before = self.previous.act(state, ref.first(self.previous.window))
        return mix(before, command, self.blend)


def mix(a: JointCommand, b: JointCommand, w: float) -> JointCommand:
    """(1 - w) a + w b, field by field (an absent feed-forward counts as zero)."""
    lerp = lambda x, y: (1.0 - w) * x + w * y  # noqa: E731
    zero = np.zeros_like(a.q)
    tau = None if a.tau_ff is None and b.tau_ff is None else lerp(
        zero if a.tau_ff is None else a.tau_ff, zero if b.tau_ff is None else b.tau_ff)  # fmt: skip
    return JointCommand(q=lerp(a.q, b.q), kp=lerp(a.kp, b.kp), kd=lerp(a.kd, b.kd), tau_ff=tau)

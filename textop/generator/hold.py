"""The stationary hold: once a stationary command ("stand", "stop", "stay still"...) has run ``HOLD_AFTER_S``,
the stream eases into the G1's standing pose and holds it instead of sampling (the model's own stand drifts)."""

from __future__ import annotations

from functools import cache

import numpy as np

from textop.motion.default_pose import default_pose_motion
from textop.motion.features import (
    CONTACTS,
    DDOF,
    DOF,
    DPOS,
    DYAW,
    HEIGHT,
    ROLL_PITCH,
    decode_roll_pitch,
    motion_to_features,
)
from textop.robot import JOINT_NAMES

_WAIST_PITCH = JOINT_NAMES.index("waist_pitch_joint")

HOLD_AFTER_S = 2.0  # a stationary command samples the model this long, then holds (see StreamingGenerator)
# ...or holds at once when a sampled stand puts the pelvis this far below the standing pose (m): the corpus's 63
# stand spans keep it at >= 0.72 m (10th percentile), the model's stand after a backward walk squatted to 0.53.
# 0.05 (was 0.1): after some histories every stand of a run crouched to 0.66-0.73 m, leaning 0.1-0.5 rad
# (bench/robot.py, vocabulary.tsv, seed 2), and a whole-body controller followed it down and drifted.
CROUCH_M = 0.05
# ...or leans its torso (pelvis pitch + waist pitch) further forward than this (rad): a stand, not a stoop.
STOOP_RAD = 0.25


def crouches_or_stoops(features: np.ndarray) -> bool:
    """Whether sampled frames (T, FEATURE_DIM) of a stand crouch or stoop (see ``CROUCH_M``, ``STOOP_RAD``)."""
    _, pitch = decode_roll_pitch(features[:, ROLL_PITCH])
    lean = pitch + features[:, DOF][:, _WAIST_PITCH]
    return bool(features[:, HEIGHT].min() < standing_height() - CROUCH_M or lean.max() > STOOP_RAD)


@cache
def standing_height() -> float:
    """The pelvis height feature of the pose a hold eases into (the G1 default pose)."""
    return float(StationaryHold._hold_target(None)[HEIGHT][0])
STATIONARY_TEXTS = frozenset({"stand", "stand still", "stand there", "stay still", "stop", "idle", "stay put",
                              "hold still", "don't move", "do not move", "freeze", "wait", "halt"})  # fmt: skip


class StationaryHold:
    """The StreamingGenerator's hold (a mixin: it reads the stream's history, future length and vocabulary)."""

    def is_stationary(self, text: str) -> bool:
        """Whether ``text`` asks the robot to stay where it is (its nearest training text is a stand)."""
        return text.strip().lower() in STATIONARY_TEXTS or self.understood_as(text) in STATIONARY_TEXTS

    def _hold_features(self) -> np.ndarray:
        """The next frames of a hold: from the last frame, ease (smoothstep over 1 s) into the standing pose of
        ``_hold_target``, with no root motion at all."""
        last = self.history[-1].astype(np.float64)
        target = self._hold_target(last)
        n = self.future_len
        if self._hold_k == 0:
            self._hold_from = last.copy()
        start = self._hold_from
        s = np.clip((self._hold_k + np.arange(1, n + 2)) / 50.0, 0.0, 1.0)  # 1 s of easing
        w = s * s * (3 - 2 * s)
        self._hold_k += n
        out = np.repeat(start[None], n + 1, axis=0)
        for sl in (ROLL_PITCH, HEIGHT, DOF):
            out[:, sl] = (1 - w[:, None]) * start[sl] + w[:, None] * target[sl]
        out[:, DYAW], out[:, DPOS], out[:, CONTACTS] = 0.0, 0.0, 1.0
        out[:-1, DDOF] = np.diff(out[:, DOF], axis=0)
        return out[:-1]

    @staticmethod
    def _hold_target(last: np.ndarray) -> np.ndarray:
        """The feature frame a hold eases into: the G1 default pose, where the runtime starts the robot. Measured
        (bundled model, seed 0, "stand:5, walk:3"): a walk after a hold in the default pose covers 1.66 m, after a
        hold in the model's rest pose (a still moment of its data) 0.32 m."""
        feats, _ = motion_to_features(default_pose_motion(2))
        return feats[-1].astype(np.float64)

"""Per-frame feature of the Bandai-Namco human skeleton, for the paper's "DART+Retarget" baseline.

The baseline generates motion on the HUMAN skeleton and retargets it to the G1 afterwards, so its
generator needs a human feature. This one keeps the root part of our 69-d G1 feature (incremental,
heading-invariant) and takes the body part from DART's component list (paper appendix: body
positions and velocities in the character frame, body rotations as 6D in the base frame):

    [sin roll, cos roll - 1, sin pitch, cos pitch - 1, dyaw, dp (3, yaw frame of t), root height,
     body positions relative to the root in the yaw frame (20 x 3),
     body rotations relative to the root frame as 6D (20 x 6),
     body displacements to the next frame in the yaw frame of t (20 x 3)]      = 249 dims

over a fixed set of 21 joints (``BANDAI_JOINTS``: the BVH's joints without its static ground-level
'joint_Root' and the zero-length End Sites); the root is 'Hips'. Roll/pitch/yaw are those of the
*root frame* ``R_hips @ ROOT_FRAME``: the BVH's Hips axes (x along the spine, -y to the left) turned
to x forward, y left, z up, so that yaw is the heading. Unlike DART, the root is not window-relative
(as in our feature: deltas integrated from the start pose). No foot contacts: the retargeter finds
them from the joint positions.

``decode_arrays`` inverts ``encode`` exactly (global joint positions and orientations, given the
world xy and yaw of the first frame); the displacements are redundant there and unused. numpy only:
the geometric (FK) training losses are G1-specific and off for this representation, so nothing
decodes it in torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from textop.geometry import (
    array_namespace,
    matrix_from_6d,
    matrix_to_6d,
    matrix_to_quat,
    quat_continuous,
    quat_from_euler,
    quat_to_euler,
    quat_to_matrix,
    rotate_z,
)
from textop.motion import representations as _reps
from textop.motion.features import decode_roll_pitch, encode_root, integrate_root

BANDAI_JOINTS: tuple[str, ...] = (
    "Hips", "Spine", "Chest", "Neck", "Head",
    "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L",
    "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R",
    "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L",
    "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R",
)  # fmt: skip
BANDAI_PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)
NUM_JOINTS = len(BANDAI_JOINTS)
NUM_BODY = NUM_JOINTS - 1  # without the root

# Columns: the root frame's x (forward), y (left), z (up) in the Bandai Hips axes (x up the spine,
# y toward the right hip, z forward), measured on the clips. A proper rotation.
ROOT_FRAME = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
FPS = 50.0


@dataclass
class HumanDecoded(_reps.Decoded):
    """``Decoded`` plus the global orientations (T, 21, 4) wxyz of all joints; ``body_pos`` holds the
    global joint positions (T, 21, 3) and ``root_quat`` the Hips orientation (as in the BVH)."""

    orientations: Any = None


def joint_index(joint_names) -> np.ndarray:
    """Indices of ``BANDAI_JOINTS`` in a skeleton's joint list (raises naming the missing joints)."""
    names = list(joint_names)
    missing = [j for j in BANDAI_JOINTS if j not in names]
    if missing:
        raise ValueError(f"not a Bandai-Namco skeleton: joints {', '.join(missing)} missing")
    return np.array([names.index(j) for j in BANDAI_JOINTS])


class HumanBandai(_reps.Representation):
    """The 249-d Bandai human feature (see the module doc). ``encode`` takes any clip with
    ``positions`` (T, J, 3), ``orientations`` (T, J, 4) wxyz, ``joint_names`` and ``fps`` (50 Hz)."""

    name = "human_bandai"
    skeleton = "bandai"
    slices, dim = _reps._layout([("roll_pitch", 4), ("dyaw", 1), ("dpos", 3), ("height", 1),
                                 ("body_pos", 3 * NUM_BODY), ("body_rot", 6 * NUM_BODY),
                                 ("body_vel", 3 * NUM_BODY)])  # fmt: skip

    def encode(self, clip) -> np.ndarray:
        if clip.orientations is None:
            raise ValueError(f"{getattr(clip, 'source', '')}: the human feature needs joint orientations")
        if abs(float(clip.fps) - FPS) > 1e-6:
            raise ValueError(f"{getattr(clip, 'source', '')}: resample to {FPS:g} Hz first (got {clip.fps:g})")
        idx = joint_index(clip.joint_names)
        return self.encode_arrays(np.asarray(clip.positions, np.float64)[:, idx],
                                  np.asarray(clip.orientations, np.float64)[:, idx])  # fmt: skip

    def encode_arrays(self, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """Global positions (T, 21, 3) and orientations (T, 21, 4) in ``BANDAI_JOINTS`` order -> (T-1, 249)."""
        if pos.ndim != 3 or pos.shape[1:] != (NUM_JOINTS, 3) or quat.shape != (*pos.shape[:2], 4):
            raise ValueError(f"expected (T, {NUM_JOINTS}, 3) positions and (T, {NUM_JOINTS}, 4) orientations, "
                             f"got {pos.shape} and {quat.shape}")  # fmt: skip
        if len(pos) < 2:
            raise ValueError("the human feature needs at least 2 frames")
        rot = quat_to_matrix(quat)
        r_root = rot[:, 0] @ ROOT_FRAME
        roll, pitch, yaw = quat_to_euler(matrix_to_quat(r_root))
        root = pos[:, 0]
        roll_pitch, dyaw, dp, height = encode_root(root, roll, pitch, yaw)
        body = pos[:, 1:]
        rel = rotate_z(-yaw[:, None], body - root[:, None])
        rel_rot = np.swapaxes(r_root, -1, -2)[:, None] @ rot[:, 1:]  # in the root frame
        d6 = matrix_to_6d(rel_rot)
        vel = rotate_z(-yaw[:-1, None], body[1:] - body[:-1])
        t = len(pos) - 1
        parts = [roll_pitch, dyaw, dp, height, rel[:-1].reshape(t, -1), d6[:-1].reshape(t, -1), vel.reshape(t, -1)]
        return np.concatenate(parts, axis=-1)

    @staticmethod
    def heading(hips_quat) -> np.ndarray:
        """Yaw (...) of the root frame of Hips orientations (..., 4): the ``init_yaw`` a decode starts from."""
        r = quat_to_matrix(np.asarray(hips_quat, np.float64)) @ ROOT_FRAME
        return np.arctan2(r[..., 1, 0], r[..., 0, 0])

    def _root(self, feats, init_pos, init_yaw):
        """Root roll/pitch/yaw and positions of every frame (yaw and xy integrated from the start)."""
        s = self.slices
        roll, pitch = decode_roll_pitch(feats[..., s["roll_pitch"]])
        dyaw = feats[..., s["dyaw"]][..., 0]
        yaw, xy = integrate_root(dyaw[:-1], feats[:-1, s["dpos"]], np.asarray(init_pos), np.asarray(init_yaw))
        return roll, pitch, yaw, np.concatenate([xy, feats[..., s["height"]]], axis=-1)

    def decode_arrays(self, feats, init_pos, init_yaw, dof_guess=None) -> HumanDecoded:
        """feats (T, 249), init_pos (3,) (xy used), init_yaw () -> global joint positions/orientations."""
        if array_namespace(feats) is not np or np.ndim(feats) != 2 or feats.shape[1] != self.dim:
            raise ValueError(f"{self.name}: decode takes a numpy (T, {self.dim}) array (no torch path: the "
                             f"G1 FK losses are off for a human skeleton), got {type(feats).__name__} "
                             f"{tuple(np.shape(feats))}")  # fmt: skip
        feats = np.asarray(feats, np.float64)
        s, t = self.slices, len(feats)
        roll, pitch, yaw, root = self._root(feats, np.asarray(init_pos, np.float64), float(init_yaw))
        q_root = quat_from_euler(roll, pitch, yaw)
        r_root = quat_to_matrix(q_root)
        rel = feats[:, s["body_pos"]].reshape(t, NUM_BODY, 3)
        body = root[:, None] + rotate_z(yaw[:, None], rel)
        rel_rot = matrix_from_6d(feats[:, s["body_rot"]].reshape(t, NUM_BODY, 6))
        rot = np.concatenate([(r_root @ ROOT_FRAME.T)[:, None], r_root[:, None] @ rel_rot], axis=1)
        quat = matrix_to_quat(rot)
        for j in range(NUM_JOINTS):
            quat[:, j] = quat_continuous(quat[:, j])
        pos = np.concatenate([root[:, None], body], axis=1)
        return HumanDecoded(root_pos=root, root_quat=quat[:, 0], body_pos=pos, orientations=quat)

    def next_pose(self, feats, decoded, init_yaw):
        feats = np.asarray(feats, np.float64)
        s = self.slices
        last_yaw = float(init_yaw) + float(feats[:-1, s["dyaw"]].sum())
        pos = decoded.root_pos[-1] + rotate_z(np.asarray(last_yaw), feats[-1, s["dpos"]])
        pos[2] = decoded.root_pos[-1, 2]
        return pos, last_yaw + float(feats[-1, s["dyaw"]][0])

    def decode(self, feats, start, fps: float = FPS, labels=(), source: str = "", dof_guess=None):
        raise TypeError(f"{self.name} features decode to a human skeleton, not a G1 Motion: use "
                        "decode_arrays or textop.baselines.human_data.features_to_human")  # fmt: skip


_reps.HUMAN_REPRESENTATIONS.setdefault(HumanBandai.name, HumanBandai())

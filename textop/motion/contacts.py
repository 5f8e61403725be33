"""Foot contacts by the paper's rule (after PBHC): a foot is in contact when its ankle moves less than
sqrt(0.002) m to the next frame and is below 0.2 m. Computed at the motion's own frame rate (50 Hz)."""

from __future__ import annotations

import numpy as np

from textop.robot.g1 import FEET_BODIES, body_index

VEL_THRESHOLD = 0.002  # squared displacement per frame, m^2
HEIGHT_THRESHOLD = 0.2  # ankle height, m


def contacts_from_ankles(
    ankle_pos: np.ndarray, vel_threshold: float = VEL_THRESHOLD, height_threshold: float = HEIGHT_THRESHOLD
) -> np.ndarray:
    """ankle_pos (T, 2, 3) left/right -> contacts (T, 2) in {0, 1}; the last frame repeats the one before."""
    disp2 = np.sum(np.diff(ankle_pos, axis=0) ** 2, axis=-1)  # (T-1, 2)
    disp2 = np.concatenate([disp2, disp2[-1:]], axis=0)
    return ((disp2 < vel_threshold) & (ankle_pos[..., 2] < height_threshold)).astype(np.float64)


def compute_contacts(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray) -> np.ndarray:
    from textop.robot.kinematics import fk_mujoco

    pos, _ = fk_mujoco(root_pos, root_quat, dof_pos)
    return contacts_from_ankles(pos[:, body_index(FEET_BODIES)])

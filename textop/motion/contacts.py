"""Foot contacts. Two rules, for two uses:

- the paper's (after PBHC), the feature's contact channel: the ankle moves less than sqrt(0.002) m to the next
  frame (slower than 2.2 m/s at 50 Hz) and is below 0.2 m. It marks nearly every frame of a walk, swing included;
- true contact, what a person is shown (``motion info``): the ankle slower than 0.3 m/s horizontally and within
  8 cm of the floor. On LAFAN1 walks the G1's stance ankles sit at 0.045-0.055 m and move < 0.1 m/s, its
  swing ankles at ~0.1 m and 1-2 m/s (``true_contacts`` separates them; tested on a real clip)."""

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


TRUE_SPEED = 0.3  # m/s, horizontal ankle speed
TRUE_HEIGHT = 0.08  # m, ankle (roll link) height


def true_contacts(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray, fps: float = 50.0) -> np.ndarray:
    """(T, 2) bool left/right: the foot stands on the floor (slow and low), not merely 'slower than 2.2 m/s'."""
    from textop.robot.kinematics import fk_mujoco

    pos, _ = fk_mujoco(root_pos, root_quat, dof_pos)
    ankle = pos[:, body_index(FEET_BODIES)]
    speed = np.linalg.norm(np.gradient(ankle[..., :2], 1.0 / fps, axis=0), axis=-1)
    return (speed < TRUE_SPEED) & (ankle[..., 2] < TRUE_HEIGHT)

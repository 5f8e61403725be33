"""Forward kinematics of the G1 over whole sequences: MuJoCo (numpy) and differentiable torch.

Both return world positions (..., 30, 3) and wxyz orientations (..., 30, 4) of the body frames
in BODY_NAMES order, from root position, root quaternion (wxyz) and the 29 joint angles.
"""

from __future__ import annotations

import numpy as np

from textop.geometry import quat_normalize, quat_positive_w, quat_to_euler
from textop.robot.g1 import BODY_NAMES, JOINT_NAMES, NUM_DOF, load_model


def fk_mujoco(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray):
    """(T,3), (T,4), (T,29) -> body_pos (T,30,3), body_quat (T,30,4), via mj_kinematics per frame."""
    import mujoco

    model = load_model()
    data = mujoco.MjData(model)
    qpos = np.concatenate([root_pos, quat_normalize(root_quat), dof_pos], axis=-1)
    qpos = np.atleast_2d(qpos)
    n = len(qpos)
    pos = np.empty((n, len(BODY_NAMES), 3))
    quat = np.empty((n, len(BODY_NAMES), 4))
    for t in range(n):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        pos[t] = data.xpos[1:]
        quat[t] = data.xquat[1:]
    return pos, quat


_WRISTS = [BODY_NAMES.index("left_wrist_yaw_link"), BODY_NAMES.index("right_wrist_yaw_link")]
_ANKLES = [BODY_NAMES.index("left_ankle_roll_link"), BODY_NAMES.index("right_ankle_roll_link")]
_WAIST_PITCH = JOINT_NAMES.index("waist_pitch_joint")


def torso_lean(root_quat: np.ndarray, dof_pos: np.ndarray) -> np.ndarray:
    """(T,) forward lean of the torso in rad: the pelvis pitch plus the waist pitch (a bow, a bent-over rest)."""
    return quat_to_euler(root_quat)[1] + np.atleast_2d(dof_pos)[:, _WAIST_PITCH]


def wrist_heights(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray) -> np.ndarray:
    """(T, 2): height of the left and right wrist above the pelvis, the measure of which hand is up."""
    return limb_heights(root_pos, root_quat, dof_pos)[0]


def limb_heights(root_pos: np.ndarray, root_quat: np.ndarray, dof_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 2) left/right wrist height above the pelvis and (T, 2) left/right ankle height (world z), one FK pass."""
    pos, _ = fk_mujoco(root_pos, root_quat, dof_pos)
    return pos[:, _WRISTS, 2] - np.atleast_2d(root_pos)[:, 2:3], pos[:, _ANKLES, 2]


class TorchFK:
    """Differentiable FK built from the compiled MuJoCo tree (same frames as ``fk_mujoco``)."""

    def __init__(self, device=None, dtype=None):
        import torch

        model = load_model()
        self.parent = [int(p) - 1 for p in model.body_parentid[1:]]  # -1 = world
        jnt_of_body = {int(model.jnt_bodyid[j]): j for j in range(1, model.njnt)}
        self.dof_index = [
            int(model.jnt_qposadr[jnt_of_body[b]]) - 7 if b in jnt_of_body else -1 for b in range(1, model.nbody)
        ]
        kw = {"device": device, "dtype": dtype or torch.float32}
        from textop.geometry import quat_to_matrix

        self.local_pos = torch.tensor(model.body_pos[1:], **kw)
        self.local_rot = quat_to_matrix(torch.tensor(model.body_quat[1:], **kw))
        axes = np.zeros((model.nbody - 1, 3))
        anchors = np.zeros((model.nbody - 1, 3))
        for b, j in jnt_of_body.items():
            axes[b - 1] = model.jnt_axis[j]
            anchors[b - 1] = model.jnt_pos[j]
        self.axis = torch.tensor(axes, **kw)
        self.anchor = torch.tensor(anchors, **kw)
        assert sum(i >= 0 for i in self.dof_index) == NUM_DOF

    def to(self, device=None, dtype=None) -> TorchFK:
        for k in ("local_pos", "local_rot", "axis", "anchor"):
            setattr(self, k, getattr(self, k).to(device=device, dtype=dtype))
        return self

    @staticmethod
    def _axis_rotation(axis, angle):
        """Rodrigues: rotation matrices (..., 3, 3) about a fixed unit axis (3,)."""
        import torch

        x, y, z = axis
        k = torch.stack(
            [
                torch.stack([0 * x, -z, y]),
                torch.stack([z, 0 * x, -x]),
                torch.stack([-y, x, 0 * x]),
            ]
        )
        s, c = torch.sin(angle)[..., None, None], torch.cos(angle)[..., None, None]
        eye = torch.eye(3, dtype=angle.dtype, device=angle.device)
        return eye + s * k + (1 - c) * (k @ k)

    def __call__(self, root_pos, root_quat, dof_pos, return_matrix: bool = False):
        """(...,3), (...,4) wxyz, (...,29) -> body_pos (...,30,3), body_rot (...,30,3,3) or quat (...,30,4)."""
        import torch

        from textop.geometry import quat_to_matrix

        root_rot = quat_to_matrix(quat_normalize(root_quat))
        pos, rot = [], []
        for b, parent in enumerate(self.parent):
            if parent < 0:
                p, r = root_pos, root_rot  # the floating base
            else:
                p = pos[parent] + (rot[parent] @ self.local_pos[b][:, None])[..., 0]
                r = rot[parent] @ self.local_rot[b]
                d = self.dof_index[b]
                if d >= 0:
                    rj = self._axis_rotation(self.axis[b], dof_pos[..., d])
                    if bool(torch.any(self.anchor[b] != 0)):
                        a = self.anchor[b][:, None]
                        p = p + (r @ a)[..., 0] - (r @ rj @ a)[..., 0]
                    r = r @ rj
            pos.append(p)
            rot.append(r)
        body_pos = torch.stack(pos, dim=-2)
        body_rot = torch.stack(rot, dim=-3)
        if return_matrix:
            return body_pos, body_rot
        return body_pos, matrix_to_quat_torch(body_rot)


def matrix_to_quat_torch(m):
    """(..., 3, 3) -> (..., 4) wxyz, w >= 0, differentiable (branch on the largest diagonal term)."""
    import torch

    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    candidates = torch.stack(
        [
            1 + m00 + m11 + m22,
            1 + m00 - m11 - m22,
            1 - m00 + m11 - m22,
            1 - m00 - m11 + m22,
        ],
        dim=-1,
    )
    best = candidates.argmax(dim=-1, keepdim=True)
    s = torch.sqrt(torch.clamp(candidates, min=1e-12))  # = 4 * |component| * ... up to factor 2
    w = torch.stack(
        [s[..., 0], (m[..., 2, 1] - m[..., 1, 2]) / s[..., 1], (m[..., 0, 2] - m[..., 2, 0]) / s[..., 2],
         (m[..., 1, 0] - m[..., 0, 1]) / s[..., 3]], dim=-1)  # fmt: skip
    x = torch.stack(
        [(m[..., 2, 1] - m[..., 1, 2]) / s[..., 0], s[..., 1], (m[..., 0, 1] + m[..., 1, 0]) / s[..., 2],
         (m[..., 0, 2] + m[..., 2, 0]) / s[..., 3]], dim=-1)  # fmt: skip
    y = torch.stack(
        [(m[..., 0, 2] - m[..., 2, 0]) / s[..., 0], (m[..., 0, 1] + m[..., 1, 0]) / s[..., 1], s[..., 2],
         (m[..., 1, 2] + m[..., 2, 1]) / s[..., 3]], dim=-1)  # fmt: skip
    z = torch.stack(
        [(m[..., 1, 0] - m[..., 0, 1]) / s[..., 0], (m[..., 0, 2] + m[..., 2, 0]) / s[..., 1],
         (m[..., 1, 2] + m[..., 2, 1]) / s[..., 2], s[..., 3]], dim=-1)  # fmt: skip
    q = torch.stack([w, x, y, z], dim=-2)  # (..., 4 components, 4 candidates)
    q = torch.gather(q, -1, best[..., None, :].expand(*best.shape[:-1], 4, 1))[..., 0] * 0.5
    q = q / torch.linalg.norm(q, dim=-1, keepdim=True)
    return quat_positive_w(q)

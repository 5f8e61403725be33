"""Where the arms put the robot's centre of mass, from the joint angles alone (numpy or torch, batched).

The hybrid's walking prior sees the arms where it aimed them itself, not where the reference holds them, so it
balances a body whose CoM it misplaces: both hands raised in front put the CoM 5-8 cm further forward than it
believes, the pelvis pitched 10 deg forward, and every correcting step walked on (bench/robot.py: 0.2-0.4 m of
travel in a stationary command). ``arm_com`` gives that displacement so the prior can be told about it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from textop.geometry import quat_to_matrix
from textop.geometry.rotations import array_namespace
from textop.robot import JOINT_NAMES, load_model


@lru_cache(maxsize=1)
def _chain() -> dict:
    """The pelvis-rooted chains to the arms' bodies: per body its parent (index in the chain, -1 the pelvis),
    offset and rotation in the parent, joint (index in the G1 order) and axis, and mass share at its CoM."""
    model = load_model()
    arm = {JOINT_NAMES.index(n) for n in JOINT_NAMES if any(k in n for k in ("shoulder", "elbow", "wrist"))}
    body_dof = {int(model.jnt_bodyid[j]): int(model.jnt_qposadr[j]) - 7 for j in range(1, model.njnt)}
    moved = {b for b, d in body_dof.items() if d in arm}
    keep = set()
    for b in moved:
        while b > 1:
            keep.add(b)
            b = int(model.body_parentid[b])
    bodies = sorted(keep)  # MuJoCo numbers parents before children
    index = {b: i for i, b in enumerate(bodies)}
    axis = model.jnt_axis[[model.body_jntadr[b] for b in bodies]]
    skew = np.array([[[0, -z, y], [z, 0, -x], [-y, x, 0]] for x, y, z in axis], dtype=np.float64)
    rot = quat_to_matrix(model.body_quat[bodies].copy())
    total = float(model.body_mass[1:].sum())
    return {
        "parent": [index.get(int(model.body_parentid[b]), -1) for b in bodies],
        "dof": [body_dof[b] for b in bodies],
        "pos": model.body_pos[bodies].copy(),
        # The body's rotation in its parent at joint angle q (Rodrigues): rot + sin q rot_k + (1 - cos q) rot_k2.
        "rot": rot,
        "rot_k": rot @ skew,
        "rot_k2": rot @ skew @ skew,
        "com": model.body_ipos[bodies].copy(),
        "share": np.array([model.body_mass[b] / total if b in moved else 0.0 for b in bodies]),
    }


def arm_com(dof_pos):
    """(N, 29) joint angles -> (N, 3): the arm bodies' contribution to the robot's CoM, sum of mass share times
    position, in the pelvis frame (m). The difference between two arm poses is how far the CoM moves."""
    xp = array_namespace(dof_pos)
    c = _chain()

    def const(a):
        return xp.asarray(a) if xp is np else xp.as_tensor(a, dtype=dof_pos.dtype, device=dof_pos.device)

    pos, rot, rot_k, rot_k2, com = (const(c[k]) for k in ("pos", "rot", "rot_k", "rot_k2", "com"))
    eye = const(np.eye(3))
    frames = []
    total = dof_pos[:, :3] * 0.0
    for i, (parent, dof) in enumerate(zip(c["parent"], c["dof"], strict=True)):
        p0, r0 = (total * 0.0, eye + total[:, :, None] * 0.0) if parent < 0 else frames[parent]
        q = dof_pos[:, dof][:, None, None]
        r = r0 @ (rot[i] + xp.sin(q) * rot_k[i] + (1.0 - xp.cos(q)) * rot_k2[i])
        p = p0 + (r0 @ pos[i][:, None])[..., 0]
        frames.append((p, r))
        if c["share"][i] > 0:
            total = total + float(c["share"][i]) * (p + (r @ com[i][:, None])[..., 0])
    return total

"""A synthetic standing Bandai skeleton for tests of the human feature and DART+Retarget (no data files)."""

from __future__ import annotations

import numpy as np

from textop.baselines.human_features import BANDAI_JOINTS, BANDAI_PARENTS, ROOT_FRAME
from textop.geometry import matrix_to_quat, quat_from_euler, quat_mul, quat_normalize, rotate_z
from textop.retarget.skeleton import HumanMotion

# Joint positions (m) of a person standing at the origin facing +x (y left, z up).
_STAND = {
    "Hips": (0, 0, 0.95), "Spine": (0, 0, 1.08), "Chest": (0, 0, 1.18), "Neck": (0, 0, 1.42), "Head": (0, 0, 1.5),
    "Shoulder_L": (0, 0.05, 1.38), "UpperArm_L": (0, 0.18, 1.38), "LowerArm_L": (0, 0.2, 1.12),
    "Hand_L": (0, 0.21, 0.88), "UpperLeg_L": (0, 0.09, 0.92), "LowerLeg_L": (0, 0.1, 0.52),
    "Foot_L": (0, 0.1, 0.1), "Toes_L": (0.12, 0.1, 0.03),
}  # fmt: skip


def standing_human(frames: int = 40, sway: float = 0.0, walk: float = 0.0, turn: float = 0.0) -> HumanMotion:
    """The 21 Bandai joints at 50 Hz: standing, optionally swaying (m), walking (m/s) and turning (rad/s)."""
    base = np.array([_STAND[j] if j in _STAND else _STAND[j.replace("_R", "_L")] for j in BANDAI_JOINTS], float)
    right = np.array([j.endswith("_R") for j in BANDAI_JOINTS])
    base[right, 1] *= -1
    t = np.arange(frames) / 50.0
    yaw = turn * t
    pos = rotate_z(yaw[:, None], np.broadcast_to(base, (frames, len(BANDAI_JOINTS), 3)))
    pos[..., 0] += walk * t[:, None] + sway * np.sin(2 * np.pi * t)[:, None]
    # Hips: the root frame (x forward, z up) in the Bandai Hips axes; the others: any fixed orientation each.
    q_yaw = quat_from_euler(0 * yaw, 0 * yaw, yaw)
    hips = quat_mul(q_yaw, np.broadcast_to(matrix_to_quat(ROOT_FRAME.T), (frames, 4)))
    local = quat_normalize(np.random.default_rng(0).standard_normal((len(BANDAI_JOINTS), 4)))
    quat = quat_mul(q_yaw[:, None], np.broadcast_to(local, (frames, len(BANDAI_JOINTS), 4)))
    quat[:, 0] = hips
    return HumanMotion(fps=50.0, joint_names=list(BANDAI_JOINTS), parents=list(BANDAI_PARENTS), positions=pos,
                       orientations=quat, skeleton="bandai", source="synthetic-stand")  # fmt: skip


def bandai_bvh(path, frames: int = 150, walk: float = 0.0, raise_arm: str = "", degrees: float = 160.0):
    """Write a Bandai-named BVH (y-up, cm, gzip when ``path`` ends in .gz) of the standing skeleton above: the
    root walking ``walk`` m/s along +x, and ``raise_arm`` ('left'/'right') swung up sideways over the first
    second to ``degrees`` at the shoulder. Every other rotation is zero, so the rest offsets are the pose."""
    import gzip
    from pathlib import Path

    base = np.array([_STAND[j] if j in _STAND else _STAND[j.replace("_R", "_L")] for j in BANDAI_JOINTS], float)
    base[[j.endswith("_R") for j in BANDAI_JOINTS], 1] *= -1
    to_bvh = lambda p: 100.0 * np.stack([p[..., 0], p[..., 2], -p[..., 1]], -1)  # noqa: E731  z-up m -> y-up cm
    children = {i: [k for k, p in enumerate(BANDAI_PARENTS) if p == i] for i in range(len(BANDAI_JOINTS))}
    lines = ["HIERARCHY"]

    def joint(i: int, depth: int) -> None:
        pad = "  " * depth
        off = to_bvh(base[i] - base[BANDAI_PARENTS[i]]) if BANDAI_PARENTS[i] >= 0 else np.zeros(3)
        chans = "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if depth == 0 else \
            "3 Zrotation Xrotation Yrotation"  # fmt: skip
        lines.extend([f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {BANDAI_JOINTS[i]}", f"{pad}{{",
                      f"{pad}  OFFSET {off[0]:.4f} {off[1]:.4f} {off[2]:.4f}", f"{pad}  CHANNELS {chans}"])  # fmt: skip
        for k in children[i]:
            joint(k, depth + 1)
        if not children[i]:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 4 0", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    joint(0, 0)
    t = np.arange(frames) / 50.0
    arm = BANDAI_JOINTS.index(f"UpperArm_{raise_arm[0].upper()}") if raise_arm else -1
    sign = 1.0 if raise_arm == "left" else -1.0  # mirror-symmetric swings (about the forward axis)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.02"]
    for k in range(frames):
        values = []
        for i in range(len(BANDAI_JOINTS)):
            if i == 0:
                values += [*to_bvh(base[0] + [walk * t[k], 0.0, 0.0]), 0.0, 0.0, 0.0]
            else:
                x = sign * degrees * min(1.0, t[k]) if i == arm else 0.0
                values += [0.0, x, 0.0]
        lines.append(" ".join(f"{v:.4f}" for v in values))
    text = "\n".join(lines) + "\n"
    path = Path(path)
    path.write_bytes(gzip.compress(text.encode())) if path.suffix == ".gz" else path.write_text(text)
    return path


# SMPL's 24 body joints of a person standing at the origin facing +x (z up, m), in SMPL order.
_SMPL_STAND = (
    (0, 0, 0.93), (-0.01, 0.07, 0.84), (-0.01, -0.07, 0.84), (-0.02, 0, 1.04), (0, 0.09, 0.47), (0, -0.09, 0.47),
    (-0.01, 0, 1.17), (-0.03, 0.09, 0.07), (-0.03, -0.09, 0.07), (-0.01, 0, 1.22), (0.09, 0.1, 0.02),
    (0.09, -0.1, 0.02), (-0.02, 0, 1.45), (-0.02, 0.07, 1.38), (-0.02, -0.07, 1.38), (0.03, 0, 1.53),
    (-0.02, 0.18, 1.38), (-0.02, -0.18, 1.38), (-0.03, 0.2, 1.12), (-0.03, -0.2, 1.12), (-0.02, 0.21, 0.88),
    (-0.02, -0.21, 0.88), (-0.01, 0.21, 0.8), (-0.01, -0.21, 0.8),
)  # fmt: skip


def phc_pickle(path, frames: int = 60, walk: float = 0.0, fps: float = 30.0, zero: bool = False):
    """Write a PHC/ASAP-style joblib pickle ({clip: {smpl_joints (T, 24, 3), fps}}) of the standing SMPL joints above,
    the body carried along +x at ``walk`` m/s; ``zero``: the joints all zero, as in files that store none."""
    import joblib

    t = np.arange(frames)[:, None, None] / fps
    joints = np.broadcast_to(np.array(_SMPL_STAND), (frames, 24, 3)) + t * np.array([walk, 0.0, 0.0])
    joblib.dump({"clip": {"smpl_joints": 0 * joints if zero else joints, "fps": fps}}, path)
    return path

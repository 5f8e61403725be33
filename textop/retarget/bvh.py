"""BVH reader: any hierarchy, per-joint channel order as the file states, y-up or z-up, any length unit."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from textop.geometry import matrix_to_quat
from textop.retarget.skeleton import (
    UNIT_SCALES,
    Y_UP_TO_Z_UP,
    HumanMotion,
    SkeletonError,
    euler_matrices,
    guess_unit,
    read_text,
)

_POS = {"xposition": 0, "yposition": 1, "zposition": 2}
_ROT = {"xrotation": "X", "yrotation": "Y", "zrotation": "Z"}


def _parse_hierarchy(tokens: list[str], path: Path):
    names, parents, offsets, channels = [], [], [], []
    stack: list[int] = []
    i, pending = 0, None
    while i < len(tokens):
        tok = tokens[i]
        up = tok.upper()
        if up in ("ROOT", "JOINT"):
            pending = tokens[i + 1]
            i += 2
        elif up == "END":  # End Site: a named leaf without channels
            pending = f"{names[stack[-1]]}_end" if stack else "end"
            i += 2
        elif tok == "{":
            names.append(pending)
            parents.append(stack[-1] if stack else -1)
            offsets.append(np.zeros(3))
            channels.append([])
            stack.append(len(names) - 1)
            i += 1
        elif tok == "}":
            stack.pop()
            i += 1
            if not stack:
                return names, parents, np.array(offsets), channels, i
        elif up == "OFFSET":
            offsets[stack[-1]] = np.array([float(v) for v in tokens[i + 1 : i + 4]])
            i += 4
        elif up == "CHANNELS":
            n = int(tokens[i + 1])
            channels[stack[-1]] = [c.lower() for c in tokens[i + 2 : i + 2 + n]]
            i += 2 + n
        else:
            raise SkeletonError(f"{path}: unexpected token {tok!r} in BVH HIERARCHY")
    raise SkeletonError(f"{path}: unbalanced braces in BVH HIERARCHY")


def read_bvh(path, up: str = "auto", unit: str = "auto") -> HumanMotion:
    """Global positions/orientations of every joint (End Sites included, named '<parent>_end').

    ``up``: 'y', 'z' or 'auto' (the axis of the body's largest extent, positive, as in the BVH convention).
    ``unit``: 'm', 'cm', 'mm', 'inch' or 'auto' (the unit that gives a human-sized body).
    Position channels replace a joint's OFFSET (files that animate translations store the full value).
    """
    path = Path(path)
    text = read_text(path)
    m = re.search(r"^\s*MOTION\s*$", text, flags=re.M)
    if m is None or "HIERARCHY" not in text[: m.start()]:
        raise SkeletonError(f"{path}: not a BVH file (needs HIERARCHY and MOTION sections)")
    head, motion = text[: m.start()], text[m.end() :]
    names, parents, offsets, channels, _ = _parse_hierarchy(head.split("HIERARCHY", 1)[1].split(), path)
    lines = motion.strip().splitlines()
    try:
        n_frames = int(lines[0].split(":")[1])
        frame_time = float(lines[1].split(":")[1])
    except (IndexError, ValueError):
        raise SkeletonError(f"{path}: bad 'Frames:'/'Frame Time:' lines in MOTION") from None
    n_ch = sum(len(c) for c in channels)
    try:
        data = np.array([float(v) for v in " ".join(lines[2:]).split()], dtype=np.float64)
    except ValueError:
        raise SkeletonError(f"{path}: non-numeric value in MOTION data") from None
    if n_ch == 0 or data.size < n_frames * n_ch:
        raise SkeletonError(f"{path}: {data.size} values for {n_frames} frames x {n_ch} channels")
    data = data[: n_frames * n_ch].reshape(n_frames, n_ch)
    if frame_time <= 0:
        raise SkeletonError(f"{path}: Frame Time must be > 0, got {frame_time}")

    t, j = n_frames, len(names)
    pos = np.zeros((t, j, 3))
    rot = np.zeros((t, j, 3, 3))
    col = 0
    for k in range(j):
        chans = channels[k]
        local_t = np.broadcast_to(offsets[k], (t, 3)).copy()
        has_pos = any(c in _POS for c in chans)
        if has_pos and parents[k] < 0:
            local_t = local_t.copy()
        rot_axes, rot_cols = "", []
        for c in chans:
            if c in _POS:
                if parents[k] < 0:
                    local_t[:, _POS[c]] = offsets[k][_POS[c]] + data[:, col]
                else:
                    local_t[:, _POS[c]] = data[:, col]
            elif c in _ROT:
                rot_axes += _ROT[c]
                rot_cols.append(col)
            else:
                raise SkeletonError(f"{path}: unknown channel {c!r} on joint {names[k]}")
            col += 1
        local_r = euler_matrices(data[:, rot_cols], rot_axes) if rot_axes else np.broadcast_to(np.eye(3), (t, 3, 3))
        p = parents[k]
        if p < 0:
            pos[:, k], rot[:, k] = local_t, local_r
        else:
            pos[:, k] = pos[:, p] + np.einsum("tij,tj->ti", rot[:, p], local_t)
            rot[:, k] = rot[:, p] @ local_r

    # Body size per axis: 10-90 % range over joints (robust to a static ground-level root such as Bandai's).
    extents = np.median(np.percentile(pos, 90, axis=1) - np.percentile(pos, 10, axis=1), axis=0)
    extent = float(extents.max()) / 0.8
    scale = guess_unit(extent) if unit == "auto" else UNIT_SCALES.get(unit)
    if scale is None:
        raise SkeletonError(f"unit must be auto or one of {', '.join(UNIT_SCALES)}, got {unit!r}")
    if up == "auto":
        axis = int(np.argmax(extents))
        up = "xyz"[axis]
    if up == "y":
        conv = Y_UP_TO_Z_UP
    elif up == "z":
        conv = np.eye(3)
    else:
        raise SkeletonError(f"{path}: up axis must be 'y' or 'z' (got {up!r})")
    pos = np.einsum("ij,tkj->tki", conv, pos) * scale
    rot = np.einsum("ij,tkjl->tkil", conv, rot)
    from textop.retarget.tables import detect_skeleton

    return HumanMotion(
        fps=1.0 / frame_time,
        joint_names=names,
        parents=parents,
        positions=pos,
        orientations=matrix_to_quat(rot),
        skeleton=detect_skeleton(names),
        source=str(path),
        meta={"up": up, "metres_per_unit": scale},
    )

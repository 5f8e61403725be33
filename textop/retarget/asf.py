"""Acclaim ASF/AMC reader (CMU mocap): skeleton from the ASF, per-frame dofs from the AMC.

A joint is named after the bone that STARTS there (``lfemur`` = hip, ``ltibia`` = knee); the root is
``root``. Bone rotation = C M C^-1 with C from the bone's ``axis`` and M from the AMC dofs, both as
rotations about fixed axes in the listed order. Lengths follow ``:units length`` (CMU: 0.45, i.e.
inches x 0.45); the world is y-up.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from textop.geometry import matrix_to_quat
from textop.retarget.skeleton import Y_UP_TO_Z_UP, HumanMotion, SkeletonError, euler_matrices, read_text

INCH = 0.0254
CMU_FPS = 120.0


def _fixed_axes(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Rotations applied about fixed axes in ``order`` (first letter first): R = R_last ... R_first."""
    return euler_matrices(np.asarray(angles_deg)[:, ::-1], order[::-1])


def parse_asf(path) -> dict:
    path = Path(path)
    lines = [ln.split("#", 1)[0].strip() for ln in read_text(path).splitlines()]
    bones: dict[str, dict] = {}
    hierarchy: dict[str, list[str]] = {}
    units = {"length": 1.0, "angle": "deg"}
    root = {"order": ["TX", "TY", "TZ", "RX", "RY", "RZ"], "axis": "XYZ", "position": np.zeros(3)}
    section, bone = "", None
    for ln in lines:
        if not ln:
            continue
        if ln.startswith(":"):
            section = ln.split()[0][1:].lower()
            continue
        words = ln.split()
        key = words[0].lower()
        if section == "units" and key in units:
            units[key] = float(words[1]) if key == "length" else words[1].lower()
        elif section == "root":
            if key == "order":
                root["order"] = [w.upper() for w in words[1:]]
            elif key == "axis":
                root["axis"] = words[1].upper()
            elif key == "position":
                root["position"] = np.array([float(v) for v in words[1:4]])
        elif section == "bonedata":
            if key == "begin":
                bone = {"dof": [], "axis": np.zeros(3), "axis_order": "XYZ", "direction": np.zeros(3), "length": 0.0}
            elif key == "end":
                if bone is None or "name" not in bone:
                    raise SkeletonError(f"{path}: bone without a name in :bonedata")
                bones[bone["name"]] = bone
                bone = None
            elif bone is not None:
                if key == "name":
                    bone["name"] = words[1]
                elif key == "direction":
                    bone["direction"] = np.array([float(v) for v in words[1:4]])
                elif key == "length":
                    bone["length"] = float(words[1])
                elif key == "axis":
                    bone["axis"] = np.array([float(v) for v in words[1:4]])
                    bone["axis_order"] = words[4].upper() if len(words) > 4 else "XYZ"
                elif key == "dof":
                    bone["dof"] = [w.lower() for w in words[1:]]
        elif section == "hierarchy" and key not in ("begin", "end"):
            hierarchy.setdefault(words[0], []).extend(words[1:])
    if not bones or "root" not in hierarchy:
        raise SkeletonError(f"{path}: not an ASF skeleton (no :bonedata or no root in :hierarchy)")
    return {"bones": bones, "hierarchy": hierarchy, "units": units, "root": root}


def parse_amc(path) -> tuple[list[dict[str, np.ndarray]], bool]:
    """Frames as {bone: values}; also whether angles are in degrees."""
    frames: list[dict[str, np.ndarray]] = []
    degrees = True
    for ln in read_text(path).splitlines():
        ln = ln.strip()
        if not ln or ln.startswith("#"):
            continue
        if ln.startswith(":"):
            if ln.upper().startswith(":RADIANS"):
                degrees = False
            continue
        words = ln.split()
        if len(words) == 1 and words[0].isdigit():
            frames.append({})
            continue
        if not frames:
            raise SkeletonError(f"{path}: data before the first frame number")
        try:
            frames[-1][words[0]] = np.array([float(v) for v in words[1:]])
        except ValueError:
            raise SkeletonError(f"{path}: bad AMC line {ln[:60]!r}") from None
    if len(frames) < 2:
        raise SkeletonError(f"{path}: {len(frames)} frame(s) in AMC")
    return frames, degrees


def read_asf_amc(asf_path, amc_path, fps: float = CMU_FPS) -> HumanMotion:
    """Global joint positions (bone starts) and bone frames of an AMC motion on its ASF skeleton."""
    asf = parse_asf(asf_path)
    frames, degrees = parse_amc(amc_path)
    bones, hier, root = asf["bones"], asf["hierarchy"], asf["root"]
    t = len(frames)
    to_deg = 1.0 if degrees else 180.0 / np.pi
    metres = INCH / asf["units"]["length"] if asf["units"]["length"] > 0 else INCH

    def values(bone: str, n: int) -> np.ndarray:
        out = np.zeros((t, n))
        for k, f in enumerate(frames):
            v = f.get(bone)
            if v is not None:
                out[k, : min(n, len(v))] = v[:n]
        return out

    # Root: translation and rotation channels in the declared order.
    rv = values("root", len(root["order"]))
    trans = np.tile(root["position"], (t, 1)).astype(np.float64)
    rot_axes, rot_cols = "", []
    for c, name in enumerate(root["order"]):
        if name.startswith("T"):
            trans[:, "XYZ".index(name[1])] += rv[:, c]
        else:
            rot_axes += name[1]
            rot_cols.append(c)
    c_root = _fixed_axes(np.zeros((1, 3)), root["axis"])[0]
    m_root = _fixed_axes(rv[:, rot_cols] * to_deg, rot_axes)
    names, parents, pos, rot = ["root"], [-1], [trans], [c_root @ m_root @ c_root.T]
    end = {"root": trans}  # where a bone's children start
    frame_of = {"root": rot[0]}

    queue = list(hier.get("root", []))
    parent_of = {child: "root" for child in queue}
    while queue:
        name = queue.pop(0)
        if name not in bones:
            raise SkeletonError(f"{asf_path}: hierarchy names unknown bone {name!r}")
        b = bones[name]
        par = parent_of[name]
        c = _fixed_axes(b["axis"][None], b["axis_order"])[0]
        if b["dof"]:
            axes = "".join(d[1].upper() for d in b["dof"] if d.startswith("r"))
            cols = [i for i, d in enumerate(b["dof"]) if d.startswith("r")]
            m = _fixed_axes(values(name, len(b["dof"]))[:, cols] * to_deg, axes) if axes else np.eye(3)[None]
        else:
            m = np.eye(3)[None]
        r = frame_of[par] @ (c @ m @ c.T)
        start = end[par]
        names.append(name)
        parents.append(names.index(par))
        pos.append(start)
        rot.append(r @ c)
        frame_of[name] = r
        end[name] = start + b["length"] * np.einsum("tij,j->ti", np.broadcast_to(r, (t, 3, 3)), b["direction"])
        for child in hier.get(name, []):
            parent_of[child] = name
            queue.append(child)

    positions = np.stack(pos, axis=1) * metres
    rotations = np.stack([np.broadcast_to(r, (t, 3, 3)) for r in rot], axis=1)
    positions = np.einsum("ij,tkj->tki", Y_UP_TO_Z_UP, positions)
    rotations = np.einsum("ij,tkjl->tkil", Y_UP_TO_Z_UP, rotations)
    from textop.retarget.tables import detect_skeleton

    return HumanMotion(
        fps=fps,
        joint_names=names,
        parents=parents,
        positions=positions,
        orientations=matrix_to_quat(rotations),
        skeleton=detect_skeleton(names),
        source=str(amc_path),
        meta={"asf": str(asf_path), "metres_per_unit": metres},
    )


def find_asf(amc_path) -> Path:
    """The skeleton of an AMC: '<subject>.asf' beside it (CMU naming 'SS_TT.amc'), else the only .asf there."""
    amc_path = Path(amc_path)
    subject = amc_path.name.split("_")[0]
    cand = amc_path.parent / f"{subject}.asf"
    if cand.is_file():
        return cand
    asfs = sorted(amc_path.parent.glob("*.asf"))
    if len(asfs) == 1:
        return asfs[0]
    raise SkeletonError(f"{amc_path}: no skeleton file {cand.name} beside it (needed to read an AMC)")

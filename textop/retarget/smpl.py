"""SMPL sources: AMASS-style npz (joints through the ``smplx`` package and the user's SMPL model files)
and PHC-style pickles that already carry ``smpl_joints`` (z-up world, metres)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from textop.retarget.skeleton import Y_UP_TO_Z_UP, HumanMotion, SkeletonError
from textop.retarget.tables import skeleton_table

SMPL_DIR_ENV = "TEXTOP_SMPL_DIR"
NUM_BODY_JOINTS = 24


def _smpl_names() -> tuple[list[str], list[int]]:
    table = skeleton_table("smpl")
    return list(table["joint_names"]), list(table["parents"])


def model_file(model_dir, gender: str, model_type: str = "smpl") -> Path:
    """The SMPL model file smplx would load, or SkeletonError naming the file that is missing."""
    if model_dir is None:
        model_dir = os.environ.get(SMPL_DIR_ENV)
    if not model_dir:
        raise SkeletonError(
            f"SMPL npz needs the SMPL body model: pass --smpl-dir or set {SMPL_DIR_ENV} to a folder with "
            f"{model_type}/{model_type.upper()}_{gender.upper()}.pkl (or .npz), downloadable after registration at "
            "https://smpl.is.tue.mpg.de (licensed, so not shipped)"
        )
    base = Path(model_dir)
    names = [f"{model_type.upper()}_{gender.upper()}.{ext}" for ext in ("pkl", "npz")]
    for folder in (base / model_type, base):
        for n in names:
            if (folder / n).is_file():
                return folder / n
    raise SkeletonError(f"SMPL model file missing: {base / model_type / names[0]} (or {names[1]}) not found")


def read_amass_npz(path, model_dir=None) -> HumanMotion:
    """AMASS npz {trans, poses, betas, mocap_framerate, gender} -> 24 SMPL joints via smplx (z-up, as AMASS)."""
    path = Path(path)
    try:
        data = dict(np.load(path, allow_pickle=True))
    except (OSError, ValueError) as e:
        raise SkeletonError(f"{path}: cannot read npz ({e})") from None
    missing = [k for k in ("trans", "poses") if k not in data]
    if missing:
        raise SkeletonError(f"{path}: not an AMASS/SMPL npz (missing {', '.join(missing)})")
    gender = str(data.get("gender", "neutral")).strip() or "neutral"
    gender = gender if gender in ("male", "female", "neutral") else "neutral"
    fps = float(np.asarray(data.get("mocap_framerate", data.get("mocap_frame_rate", 30.0))))
    model_path = model_file(model_dir, gender)
    try:
        import smplx
        import torch
    except ImportError:
        raise SkeletonError("reading SMPL npz needs the smplx package: pip install smplx") from None
    poses = np.asarray(data["poses"], dtype=np.float32)
    trans = np.asarray(data["trans"], dtype=np.float32)
    betas = np.asarray(data.get("betas", np.zeros(10)), dtype=np.float32).reshape(-1)[:10]
    model = smplx.create(str(model_path), model_type="smpl", gender=gender, num_betas=len(betas))
    with torch.no_grad():
        out = model(
            betas=torch.from_numpy(betas)[None].expand(len(poses), -1),
            global_orient=torch.from_numpy(poses[:, :3]),
            body_pose=torch.from_numpy(poses[:, 3:72]),
            transl=torch.from_numpy(trans),
        )
    joints = out.joints[:, :NUM_BODY_JOINTS].numpy().astype(np.float64)
    names, parents = _smpl_names()
    return HumanMotion(fps=fps, joint_names=names, parents=parents, positions=joints, skeleton="smpl",
                       source=str(path), meta={"gender": gender})  # fmt: skip


def read_phc_pkl(path) -> list[HumanMotion]:
    """PHC/ASAP-style joblib pickle {name: {smpl_joints (T, 24, 3), fps, ...}} -> one clip per entry."""
    import joblib

    path = Path(path)
    try:
        data = joblib.load(path)
    except Exception as e:  # joblib raises many types for non-pickles
        raise SkeletonError(f"{path}: cannot read pickle ({e})") from None
    if not isinstance(data, dict):
        raise SkeletonError(f"{path}: expected a dict of clips, got {type(data).__name__}")
    names, parents = _smpl_names()
    out = []
    for key, clip in data.items():
        if not isinstance(clip, dict) or "smpl_joints" not in clip:
            raise SkeletonError(f"{path}: clip {key!r} has no smpl_joints")
        joints = np.asarray(clip["smpl_joints"], dtype=np.float64)
        if joints.ndim != 3 or joints.shape[1] < NUM_BODY_JOINTS:
            raise SkeletonError(f"{path}: smpl_joints of {key!r} must be (T, >=24, 3), got {joints.shape}")
        if not np.any(joints):
            raise SkeletonError(f"{path}: smpl_joints of {key!r} are all zero (no human joints stored)")
        out.append(
            HumanMotion(fps=float(clip.get("fps", 30)), joint_names=names, parents=parents,
                        positions=joints[:, :NUM_BODY_JOINTS], skeleton="smpl", source=f"{path}:{key}",
                        meta={"file": str(path), "clip": str(key), "clips_in_file": len(data)})
        )  # fmt: skip
    return out


__all__ = ["read_amass_npz", "read_phc_pkl", "model_file", "Y_UP_TO_Z_UP"]

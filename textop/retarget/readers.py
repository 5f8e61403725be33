"""One entry point for human mocap files: BVH, ASF/AMC, AMASS/SMPL npz, PHC-style pickles."""

from __future__ import annotations

from pathlib import Path

from textop.retarget.skeleton import HumanMotion, SkeletonError, base_suffix

HUMAN_SUFFIXES = (".bvh", ".amc", ".npz", ".pkl")


def read_human(path, **kw) -> list[HumanMotion]:
    """Human clips in a file (a PHC pickle may hold several); format from the suffix (``.gz`` allowed)."""
    path = Path(path)
    suffix = base_suffix(path)
    if suffix == ".bvh":
        from textop.retarget.bvh import read_bvh

        return [read_bvh(path, up=kw.get("up", "auto"), unit=kw.get("unit", "auto"))]
    if suffix == ".amc":
        from textop.retarget.asf import find_asf, read_asf_amc

        return [read_asf_amc(kw.get("asf") or find_asf(path), path, fps=kw.get("fps") or 120.0)]
    if suffix == ".npz":
        from textop.retarget.smpl import read_amass_npz

        return [read_amass_npz(path, model_dir=kw.get("smpl_dir"))]
    if suffix == ".pkl":
        from textop.retarget.smpl import read_phc_pkl

        return read_phc_pkl(path)
    raise SkeletonError(f"{path}: unsupported human motion format {suffix!r} (expected {', '.join(HUMAN_SUFFIXES)})")

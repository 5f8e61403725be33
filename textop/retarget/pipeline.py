"""Human mocap file -> G1 Motion(s) at 50 Hz with contacts and a quality report."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

from textop.motion.motion import Motion
from textop.retarget.ik import IKConfig, Retargeter
from textop.retarget.quality import Quality, evaluate
from textop.retarget.readers import read_human
from textop.retarget.skeleton import HumanMotion, SkeletonError
from textop.retarget.targets import TargetConfig, Targets, build_targets

log = logging.getLogger(__name__)

EE_POINTS = {
    "left_ankle_roll_link": "ankle_left", "right_ankle_roll_link": "ankle_right",
    "left_wrist_yaw_link": "wrist_left", "right_wrist_yaw_link": "wrist_right",
}  # fmt: skip


@dataclass
class RetargetConfig:
    skeleton: str = "auto"  # auto | bandai | cmu | smpl
    targets: TargetConfig = field(default_factory=TargetConfig)
    ik: IKConfig = field(default_factory=IKConfig)


@dataclass
class RetargetResult:
    name: str
    motion: Motion
    quality: Quality
    targets: Targets
    seconds: float


_RETARGETERS: dict[int, Retargeter] = {}


def retarget_human(human: HumanMotion, config: RetargetConfig | None = None, name: str = "") -> RetargetResult:
    config = config or RetargetConfig()
    t0 = time.perf_counter()
    skeleton = None if config.skeleton == "auto" else config.skeleton
    if skeleton is None and not human.skeleton:
        raise SkeletonError(f"{human.source}: skeleton not recognised from its joint names; pass --skeleton")
    targets = build_targets(human, skeleton, config.targets)
    key = id(config.ik)
    if key not in _RETARGETERS:
        _RETARGETERS.clear()
        _RETARGETERS[key] = Retargeter(config.ik)
    motion = _RETARGETERS[key].solve(targets, source=human.source)
    ee = {body: targets.points[role] for body, role in EE_POINTS.items()}
    quality = evaluate(motion, ee_targets=_shifted(ee, motion, targets), planted=targets.contacts)
    return RetargetResult(name or Path(human.source).name, motion, quality, targets, time.perf_counter() - t0)


def _shifted(ee: dict, motion: Motion, targets: Targets) -> dict:
    """Targets moved by the per-frame height correction (stored by the solver on the targets)."""
    dz = targets.height_shift
    if dz is None:
        return ee
    return {k: v + dz[:, None] * [0.0, 0.0, 1.0] for k, v in ee.items()}


def retarget_file(path, config: RetargetConfig | None = None, **read_kw) -> list[RetargetResult]:
    """Every clip of a human mocap file retargeted to the G1."""
    out = []
    for human in read_human(path, **read_kw):
        out.append(retarget_human(human, config, name=clip_name(human)))
    return out


def clip_name(human: HumanMotion) -> str:
    """File stem ('x' for 'x.bvh.gz'); clips of a multi-clip pickle get '__<clip>' appended."""
    base = Path(human.meta.get("file", human.source)).name
    for suffix in (".gz", ".bvh", ".amc", ".npz", ".pkl"):
        base = base.removesuffix(suffix)
    if human.meta.get("clips_in_file", 1) > 1:
        clip = Path(str(human.meta["clip"])).name
        base += "__" + "".join(c if c.isalnum() or c in "-_." else "_" for c in clip)
    return base

"""Human-skeleton training clips for the DART+Retarget baseline: the corpus's Bandai-Namco BVH files with
the corpus's own text labels, at 50 Hz, split exactly as the G1 corpus is.

Each labelled G1 clip of group 'bandai' in the corpus was retargeted from one BVH file; this module reads
that BVH again, keeps the 21 joints of ``textop.baselines.human_features.BANDAI_JOINTS`` and resamples it to
50 Hz on the same time grid as the retargeter (``textop.retarget.targets``: linear for positions, here
slerp for orientations), so the G1 clip's frame-span labels apply unchanged. Each human clip takes the
G1 clip's ``source`` string, so a split by source sorts them in the same hash order; the validation
fraction is then chosen so that ``split_by_source`` puts exactly the BVH clips whose G1 clip is in the
G1 corpus's validation split (labelled clips, fraction 0.1, as ``textop eval report`` splits) into
validation: the evaluation's G1 validation clips are never human training clips.

No mirror augmentation: the Bandai rig's left and right joint frames are not mirror images of each
other (the right arm's axes are turned), so a mirrored clip's orientations are not defined by a plain
reflection; the G1 representations are mirrored, this one is not.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from textop.baselines.human_features import BANDAI_JOINTS, BANDAI_PARENTS, joint_index
from textop.geometry import quat_normalize, slerp
from textop.motion.motion import MotionError, atomic_write, load_motion
from textop.motion.resample import interp_index, lerp_at
from textop.retarget.skeleton import HumanMotion

log = logging.getLogger(__name__)

FPS = 50.0
G1_VAL_FRACTION = 0.1  # PrimitiveConfig's default: the split of the G1 generators and of the report
CACHE_VERSION = 1


@dataclass
class LabelledHuman(HumanMotion):
    """A human clip with frame-span text labels (50 Hz frames), as the primitive dataset reads them."""

    labels: list = field(default_factory=list)


def resample_human(human: HumanMotion, fps: float = FPS) -> HumanMotion:
    """Positions linearly, orientations by slerp, on the retargeter's grid: frames k / fps up to the last
    input frame's time (so a 30-fps clip of n frames gives floor((n - 1) / 30 * fps) + 1 frames)."""
    if human.orientations is None:
        raise MotionError(f"{human.source}: no joint orientations to resample")
    i, w = interp_index(human.num_frames, human.fps, fps)
    q, j = human.orientations, human.orientations.shape[1]
    pos = lerp_at(human.positions, i, w)
    quat = slerp(q[i].reshape(-1, 4), q[i + 1].reshape(-1, 4), np.repeat(w, j)).reshape(len(i), j, 4)
    return HumanMotion(fps=fps, joint_names=list(human.joint_names), parents=list(human.parents), positions=pos,
                       orientations=quat, skeleton=human.skeleton, source=human.source,
                       meta=dict(human.meta))  # fmt: skip


def bandai_subset(human: HumanMotion) -> HumanMotion:
    """The fixed 21-joint Bandai skeleton of the human feature (drops the static root and End Sites)."""
    idx = joint_index(human.joint_names)
    return HumanMotion(fps=human.fps, joint_names=list(BANDAI_JOINTS), parents=list(BANDAI_PARENTS),
                       positions=human.positions[:, idx],
                       orientations=None if human.orientations is None else human.orientations[:, idx],
                       skeleton="bandai", source=human.source, meta=dict(human.meta))  # fmt: skip


def features_to_human(rep, feats, init_pos, init_yaw: float, fps: float = FPS, source: str = "") -> HumanMotion:
    """Human features (T, D) + world xy and heading of the first frame -> the 21-joint HumanMotion."""
    d = rep.decode_arrays(np.asarray(feats, np.float64), np.asarray(init_pos, np.float64), float(init_yaw))
    return HumanMotion(fps=fps, joint_names=list(BANDAI_JOINTS), parents=list(BANDAI_PARENTS),
                       positions=d.body_pos, orientations=d.orientations, skeleton="bandai", source=source)  # fmt: skip


def _bvh_path(entry: dict, corpus: Path) -> Path:
    """The BVH named in a manifest entry: as written (relative to the working folder, as the corpus was
    built), else relative to the corpus folder's parent."""
    raw = Path(entry["source_file"][0])
    for cand in (raw, corpus.parent / raw, corpus.parent.parent / raw):
        if cand.is_file():
            return cand
    raise FileNotFoundError(f"BVH of corpus clip {entry['name']!r} not found: {raw} (is ../shared/data there?)")


def _cached(path: Path, bvh: Path) -> HumanMotion | None:
    if not path.is_file():
        return None
    st = bvh.stat()
    with np.load(path, allow_pickle=False) as d:
        key = (int(d["version"]), int(d["bvh_size"]), float(d["bvh_mtime"]))
        if key != (CACHE_VERSION, st.st_size, st.st_mtime):
            return None
        pos, quat = d["positions"].astype(np.float64), d["orientations"].astype(np.float64)
        fps, source = float(d["fps"]), str(d["source"])
    return HumanMotion(fps=fps, joint_names=list(BANDAI_JOINTS), parents=list(BANDAI_PARENTS), positions=pos,
                       orientations=quat_normalize(quat), skeleton="bandai", source=source)  # fmt: skip


def _store(path: Path, human: HumanMotion, bvh: Path) -> None:
    st = bvh.stat()
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez_compressed(f, version=CACHE_VERSION, bvh_size=st.st_size, bvh_mtime=st.st_mtime, fps=human.fps,
                                source=human.source, positions=human.positions.astype(np.float32),
                                orientations=human.orientations.astype(np.float32))  # fmt: skip

    atomic_write(path, write)


def load_bandai_clips(corpus, cache=None, limit: int = 0) -> list[LabelledHuman]:
    """Labelled 50-Hz human clips of every 'bandai' clip of a corpus built by ``textop data build``.

    ``corpus``: the corpus folder (manifest.json, clips/). ``cache``: a folder for the resampled arrays
    (reading the BVH text is the slow part; a cache entry is redone when its BVH's size or mtime changes).
    """
    from textop.retarget.bvh import read_bvh

    corpus = Path(corpus)
    manifest = corpus / "manifest.json"
    if not manifest.is_file():
        raise FileNotFoundError(f"{manifest} not found: build the corpus first (textop data build --out {corpus})")
    entries = [e for e in json.loads(manifest.read_text()) if e.get("group") == "bandai"]
    if limit:
        entries = entries[:limit]
    if not entries:
        raise MotionError(f"{manifest}: no 'bandai' clips")
    out = []
    for e in entries:
        g1 = load_motion(corpus / e["outputs"]["clip"])
        bvh = _bvh_path(e, corpus)
        cpath = Path(cache) / f"{e['name']}.npz" if cache is not None else None
        human = _cached(cpath, bvh) if cpath is not None else None
        if human is None:
            human = bandai_subset(resample_human(read_bvh(bvh), FPS))
            human.source = g1.source
            if cpath is not None:
                _store(cpath, human, bvh)
        if human.num_frames != g1.num_frames:
            log.warning("%s: %d human frames at 50 Hz, the G1 clip has %d; labels clipped", e["name"],
                        human.num_frames, g1.num_frames)  # fmt: skip
        n = human.num_frames
        labels = [(s, min(end, n), t) for s, end, t in g1.labels if s < n]
        meta = {"name": e["name"], "bvh": str(bvh)}
        out.append(LabelledHuman(fps=human.fps, joint_names=human.joint_names, parents=human.parents,
                                 positions=human.positions, orientations=human.orientations, skeleton="bandai",
                                 source=g1.source, meta=meta, labels=labels))  # fmt: skip
    log.info("%d Bandai human clips (%.1f min at 50 Hz) from %s", len(out), sum(c.num_frames for c in out) / FPS / 60,
             corpus)  # fmt: skip
    return out


def g1_validation_sources(corpus, val_fraction: float = G1_VAL_FRACTION) -> set[str]:
    """Sources of the G1 corpus clips (labelled ones, as the report loads them) in the validation split."""
    from textop.data.primitives import load_motion_folder, split_by_source

    motions = [m for m in load_motion_folder(Path(corpus) / "clips") if m.labels]
    return {m.source for m in split_by_source(motions, val_fraction)[1]}


def matching_val_fraction(clips, val_sources: set[str]) -> float:
    """The fraction for which ``split_by_source(clips, f)`` validates exactly the clips from ``val_sources``.

    Sources are split in sha1 order, so the G1 validation set restricted to these clips is a prefix of the
    same order; (m - 0.5) / n selects a prefix of m of n sources (ceil). Checked, not assumed."""
    from textop.data.primitives import split_by_source

    sources = {c.source for c in clips}
    want = sources & val_sources
    f = (len(want) - 0.5) / len(sources) if want else 0.0
    got = {c.source for c in split_by_source(clips, f)[1]}
    if got != want:
        raise MotionError(f"cannot reproduce the G1 validation split on the human clips ({len(got)} vs "
                          f"{len(want)} sources differ); were the clips' sources changed?")  # fmt: skip
    return f

"""Labels -> text spans on motions: dataset label readers, phrase tables and 'stand' detection.

Readers follow the released schemas exactly:
- BABEL (babel_v1.0_release/{train,val,...}.json): {babel_sid: {"feat_p", "dur", "seq_ann": {"labels": [{"proc_label",
  "raw_label", "seg_id", "act_cat"}]}, "frame_ann": {"labels": [... plus "start_t", "end_t" (s)]} or null}}.
  frame_ann spans are used when present, else seq_ann labels cover the whole sequence.
- KIT-ML as packaged by TMR (annotations.json): {id: {"path", "duration", "annotations": [{"seg_id", "text", "start",
  "end"}]}}.
- HumanML3D: index.csv (source_path, start_frame, end_frame, new_name) + texts/<id>.txt lines
  "caption#tokens#start#end" (start = end = 0 means the whole clip).

Still spans: the whole body counts as still where root speed < 0.15 m/s, root angular speed < 0.5 rad/s and
every joint moves slower than 0.6 rad/s (after 0.1 s smoothing). Runs of >= 1 s of still frames in a standing
posture (pelvis above 0.55 m, torso within 15 deg of upright, both wrists less than 15 cm above the pelvis) are
labelled "stand"; other still runs keep the clip label (lying still is not standing, the held moment of a bow is
the bow) or, inside a locomotion take, no label; a clip with less than 1 s of active frames is a held pose and
keeps its label throughout.

Gait spans: a take-level locomotion label ("walk", "run", "sprint": LAFAN1 names whole 3-minute takes so) covers
stops, turns, backward and sideways steps too. Inside such spans each frame is classified by its root
velocity in the heading frame (0.25 s smoothing): turning in place ("turn left/right"), backward ("walk
backwards"), sideways ("walk sideways to the left/right", Bandai's phrases), slow forward ("walk slowly"),
walking pace inside a run or sprint take ("walk"), else the take's own text; runs of a class shorter than 1 s join a
neighbour; a sideways or backward span that on average does not move that way, or turns faster than
0.4 rad/s, becomes the take's text. Without this the generator learns "walk" as a 0.4 m/s average of
everything the take contains.
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d

from textop.errors import TextopError
from textop.geometry import quat_conj, quat_mul, quat_to_axis_angle, quat_to_euler

TABLE_DIR = Path(__file__).resolve().parent / "tables"
STAND = "stand"


class LabelError(TextopError, ValueError):
    """Label data in an unexpected shape; the message names the file and the entry."""


@cache
def _table(name: str) -> dict:
    return json.loads((TABLE_DIR / f"{name}.json").read_text())


# ---------------------------------------------------------------- phrases from names
def bandai_text(content: str, style: str) -> str:
    """('walk', 'happy') -> 'walk happily'; unknown content or style raises (extend the table)."""
    table = _table("bandai_labels")
    if content not in table["content"]:
        raise LabelError(f"Bandai content {content!r} not in tables/bandai_labels.json")
    if style not in table["style"]:
        raise LabelError(f"Bandai style {style!r} not in tables/bandai_labels.json")
    return " ".join(p for p in (table["content"][content], table["style"][style]) if p)


@cache
def _styles() -> tuple[str, ...]:
    """Bandai's style phrases, longest first (so 'like an old person' is not cut as 'old person')."""
    return tuple(sorted((s for s in _table("bandai_labels")["style"].values() if s), key=len, reverse=True))


def unstyled(text: str) -> str | None:
    """'bow sadly' -> 'bow': a label without its Bandai style (the content names the motion; the 15 styles each
    give it only a few seconds of data under its own text); None for a text with no style."""
    for style in _styles():
        if text.endswith(" " + style):
            return text[: -len(style) - 1]
    return None


def parse_bandai_name(name: str) -> tuple[str, str]:
    """'dataset-1_walk-back_not-confident_001.bvh.gz' -> ('walk-back', 'not-confident')."""
    stem = Path(name).name.split(".")[0]
    parts = stem.split("_")
    if len(parts) != 4 or not parts[0].startswith("dataset-"):
        raise LabelError(f"not a Bandai-Namco clip name (dataset-N_content_style_id): {name}")
    return parts[1], parts[2]


def cmu_text(description: str) -> str:
    """CMU trial description -> text: lower case, a leading '<place> - ' context dropped, whitespace tidied."""
    text = " ".join(description.strip().split()).lower()
    if " - " in text:
        head, tail = text.split(" - ", 1)
        if tail and len(head.split()) <= 2:
            text = tail
    return text.strip(" .")


def source_text(source: str, name: str) -> str:
    """Text for a clip named by its take/file name in ``source`` ('lafan1', 'asap', 'pbhc', 'holosoma')."""
    table = _table("source_labels").get(source)
    if table is None:
        raise LabelError(f"no name table for source {source!r}")
    stem = Path(name).name.split(".")[0]
    if source == "lafan1":
        stem = re.sub(r"\d*_subject\d+$", "", stem)
    if source == "asap":
        stem = re.sub(r"^\d+-", "", stem)
        stem = re.sub(r"^(TairanTestbed_TairanTestbed_|motions_raw_tairantestbed_smpl_)", "", stem)
        stem = re.sub(r"^video_", "", stem)
    for key in sorted(table, key=len, reverse=True):  # longest prefix first ('walk' vs 'walk_back')
        if stem.startswith(key):
            return table[key]
    raise LabelError(f"{source} clip {name!r} matches no entry of tables/source_labels.json")


def coarse(text: str) -> str:
    """The paper's marker for long-horizon clip labels: <text> with angle brackets."""
    return f"\u27e8{text}\u27e9"


# ---------------------------------------------------------------- annotation readers
@dataclass
class TextSpan:
    start: float  # seconds
    end: float  # seconds, exclusive
    text: str


def read_babel(path) -> dict[str, list[TextSpan]]:
    """BABEL json -> {feat_p: spans}; frame_ann when present, else seq_ann over [0, dur)."""
    path = Path(path)
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise LabelError(f"{path}: cannot read BABEL json ({e})") from None
    out: dict[str, list[TextSpan]] = {}
    for sid, entry in data.items():
        try:
            feat_p, dur = entry["feat_p"], float(entry["dur"])
            ann = entry.get("frame_ann") or None
            spans = []
            if ann and ann.get("labels"):
                for lab in ann["labels"]:
                    text = (lab.get("proc_label") or lab.get("raw_label") or "").strip()
                    if text:
                        spans.append(TextSpan(float(lab["start_t"]), float(lab["end_t"]), text))
            else:
                for lab in (entry.get("seq_ann") or {}).get("labels") or []:
                    text = (lab.get("proc_label") or lab.get("raw_label") or "").strip()
                    if text:
                        spans.append(TextSpan(0.0, dur, text))
        except (KeyError, TypeError, ValueError) as e:
            raise LabelError(f"{path}: BABEL entry {sid!r} lacks {e}") from None
        out[feat_p] = spans
    return out


def read_kitml(path) -> dict[str, list[TextSpan]]:
    """TMR-packaged KIT-ML annotations.json -> {AMASS path: spans}."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise LabelError(f"{path}: cannot read annotations json ({e})") from None
    out: dict[str, list[TextSpan]] = {}
    for key, entry in data.items():
        try:
            out[entry["path"]] = [
                TextSpan(float(a["start"]), float(a["end"]), a["text"].strip())
                for a in entry["annotations"]
                if a["text"].strip()
            ]
        except (KeyError, TypeError, ValueError) as e:
            raise LabelError(f"{path}: KIT-ML entry {key!r} lacks {e}") from None
    return out


def read_humanml3d(index_csv, texts_dir, fps: float = 20.0) -> dict[str, dict]:
    """HumanML3D index + texts -> {new_id: {source_path, start_frame, end_frame, spans (s, relative)}}.

    ``fps`` is the frame rate of index.csv's frame numbers (HumanML3D poses: 20 fps); captions without
    timing cover the clip.
    """
    index_csv, texts_dir = Path(index_csv), Path(texts_dir)
    out: dict[str, dict] = {}
    with open(index_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    need = {"source_path", "start_frame", "end_frame", "new_name"}
    if rows and not need <= set(rows[0]):
        raise LabelError(f"{index_csv}: columns {sorted(rows[0])}, expected {sorted(need)}")
    for row in rows:
        hid = Path(row["new_name"]).stem
        start, end = int(row["start_frame"]), int(row["end_frame"])
        txt = texts_dir / f"{hid}.txt"
        if not txt.is_file():
            continue
        dur = (end - start) / fps if end > start else float("inf")
        spans = []
        for line in txt.read_text().splitlines():
            parts = line.strip().split("#")
            if len(parts) < 4 or not parts[0].strip():
                continue
            s, e = float(parts[2] or 0), float(parts[3] or 0)
            if s == 0 and e == 0:
                s, e = 0.0, dur
            spans.append(TextSpan(s, e, parts[0].strip()))
        out[hid] = {"source_path": row["source_path"], "start_frame": start, "end_frame": end, "spans": spans}
    return out


def spans_to_frames(spans: list[TextSpan], fps: float, num_frames: int) -> list[tuple[int, int, str]]:
    """Second spans -> frame labels [start, end) clipped to the motion; empty spans dropped."""
    out = []
    for sp in spans:
        s = max(0, int(round(sp.start * fps)))
        e = num_frames if not np.isfinite(sp.end) else min(num_frames, int(round(sp.end * fps)))
        if e > s:
            out.append((s, e, sp.text))
    return out


# ---------------------------------------------------------------- still spans -> "stand"
@dataclass
class StillConfig:
    root_speed: float = 0.15  # m/s
    root_angular_speed: float = 0.5  # rad/s
    joint_speed: float = 0.6  # rad/s, max over joints
    min_duration: float = 1.0  # s
    min_height: float = 0.55  # m, pelvis; below this a still body is not standing
    max_lean: float = 0.26  # rad (15 deg) of torso pitch (root + waist) or root roll; beyond: a held bow
    max_wrist: float = 0.15  # m of either wrist above the pelvis; beyond: a held raised hand
    smooth_s: float = 0.1


def still_mask(motion, cfg: StillConfig | None = None) -> np.ndarray:
    """(T,) bool: frames where the whole body is still (thresholds in StillConfig)."""
    cfg = cfg or StillConfig()
    fps, n = motion.fps, motion.num_frames
    sigma = max(cfg.smooth_s * fps / 2, 1e-3)
    pos = gaussian_filter1d(motion.root_pos, sigma, axis=0, mode="nearest")
    dof = gaussian_filter1d(motion.dof_pos, sigma, axis=0, mode="nearest")
    v = np.linalg.norm(np.gradient(pos, axis=0), axis=1) * fps
    dq = quat_mul(quat_conj(motion.root_quat[:-1]), motion.root_quat[1:])
    w = np.linalg.norm(quat_to_axis_angle(dq), axis=-1) * fps
    w = gaussian_filter1d(np.concatenate([w, w[-1:]]), sigma, mode="nearest")
    jv = np.abs(np.gradient(dof, axis=0)).max(axis=1) * fps
    return (v < cfg.root_speed) & (w < cfg.root_angular_speed) & (jv < cfg.joint_speed) & (n > 1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def upright_mask(motion, cfg: StillConfig | None = None) -> np.ndarray:
    """(T,) bool: frames in a plain standing posture - pelvis high, torso upright, both hands low."""
    from textop.robot import torso_lean, wrist_heights

    cfg = cfg or StillConfig()
    roll = quat_to_euler(motion.root_quat)[0]
    lean = torso_lean(motion.root_quat, motion.dof_pos)
    wrists = wrist_heights(motion.root_pos, motion.root_quat, motion.dof_pos).max(axis=1)
    return (
        (motion.root_pos[:, 2] >= cfg.min_height)
        & (np.abs(lean) < cfg.max_lean)
        & (np.abs(roll) < cfg.max_lean)
        & (wrists < cfg.max_wrist)
    )


def _still_runs(mask: np.ndarray, fps: float, cfg: StillConfig) -> list[tuple[int, int]]:
    min_frames = int(np.ceil(cfg.min_duration * fps))
    return [(s, e) for s, e in _runs(mask) if e - s >= min_frames]


def stand_spans(motion, cfg: StillConfig | None = None) -> list[tuple[int, int]]:
    """Frame runs [s, e) still for >= min_duration in a standing posture (``upright_mask``)."""
    cfg = cfg or StillConfig()
    return _still_runs(still_mask(motion, cfg) & upright_mask(motion, cfg), motion.fps, cfg)


def label_clip(motion, text: str, cfg: StillConfig | None = None, stand: str = STAND) -> list[tuple[int, int, str]]:
    """Clip-level ``text`` on the active frames, ``stand`` on still spans (>= 1 s); returns sorted labels.

    A still span in another posture belongs to the clip's action (the held moment of a bow, a raised hand),
    except in a locomotion take (LOCOMOTION), where it is left unlabelled: LAFAN1's sprint takes hold the
    actor bent over catching breath for seconds, which is neither "stand" nor "walk"."""
    cfg = cfg or StillConfig()
    still, upright = still_mask(motion, cfg), upright_mask(motion, cfg)
    stands = _still_runs(still & upright, motion.fps, cfg)
    holds = _still_runs(still & ~upright, motion.fps, cfg) if text in LOCOMOTION else []
    active = motion.num_frames - sum(e - s for s, e in stands + holds)
    if active < cfg.min_duration * motion.fps:
        return [(0, motion.num_frames, text)]  # a held pose: the whole clip is what the label describes
    labels, cursor = [], 0
    for s, e, t in sorted([(s, e, stand) for s, e in stands] + [(s, e, None) for s, e in holds], key=lambda r: r[0]):
        if s > cursor:
            labels.append((cursor, s, text))
        if t is not None:
            labels.append((s, e, t))
        cursor = e
    if cursor < motion.num_frames:
        labels.append((cursor, motion.num_frames, text))
    return labels


# ---------------------------------------------------------------- gait spans inside locomotion takes
LOCOMOTION = ("walk", "run", "sprint")
FAST = ("run", "sprint")  # takes whose walking-pace stretches are "walk"


@dataclass
class GaitConfig:
    smooth_s: float = 0.25
    turn_rate: float = 0.6  # rad/s: turning in place above this with speed under turn_speed
    turn_speed: float = 0.3  # m/s
    backward: float = 0.2  # m/s backward speed that beats the forward one
    sideways: float = 0.2  # m/s lateral speed that beats the forward one
    slow: float = 0.4  # m/s: forward walking under this is "walk slowly"
    run_walk: float = 1.2  # m/s: inside a run take, forward speed under this is walking
    min_duration: float = 1.0  # s
    max_turn_rate: float = 0.4  # rad/s: a sideways or backward span turning faster is a curve (_goes_as_named)


def heading_velocity(motion, smooth_s: float = 0.25) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame (forward, leftward) root speed in the heading frame (m/s) and yaw rate (rad/s, left +)."""
    fps = motion.fps
    sigma = max(smooth_s * fps / 2, 1e-3)
    yaw = np.unwrap(quat_to_euler(motion.root_quat)[2])
    v = np.gradient(motion.root_pos[:, :2], axis=0) * fps
    c, s = np.cos(yaw), np.sin(yaw)
    fwd, left = c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]
    rate = np.gradient(yaw) * fps
    return tuple(gaussian_filter1d(x, sigma, mode="nearest") for x in (fwd, left, rate))


def gait_labels(motion, s: int, e: int, text: str, cfg: GaitConfig | None = None) -> list[tuple[int, int, str]]:
    """Frames [s, e) of a locomotion span split into gait phrases (see the module doc)."""
    cfg = cfg or GaitConfig()
    fwd, left, rate = (x[s:e] for x in heading_velocity(motion, cfg.smooth_s))
    speed = np.hypot(fwd, left)
    classes = np.full(e - s, text, dtype=object)
    if text in FAST:
        classes[fwd < cfg.run_walk] = "walk"
    classes[(fwd < cfg.slow) & (fwd >= 0) & (classes == "walk")] = "walk slowly"
    classes[(left > cfg.sideways) & (left > np.abs(fwd))] = "walk sideways to the left"
    classes[(-left > cfg.sideways) & (-left > np.abs(fwd))] = "walk sideways to the right"
    classes[(-fwd > cfg.backward) & (-fwd > np.abs(left))] = "walk backwards"
    turning = (speed < cfg.turn_speed) & (np.abs(rate) > cfg.turn_rate)
    classes[turning] = np.where(rate[turning] > 0, "turn left", "turn right")
    runs = _class_runs(classes)
    min_frames = int(np.ceil(cfg.min_duration * motion.fps))
    while len(runs) > 1 and min(b - a for a, b, _ in runs) < min_frames:  # shortest run joins its longer neighbour
        lengths = [b - a for a, b, _ in runs]
        i = int(np.argmin(lengths))
        j = max((k for k in (i - 1, i + 1) if 0 <= k < len(runs)), key=lengths.__getitem__)
        lo, hi = min(i, j), max(i, j)
        runs[lo : hi + 1] = [(runs[lo][0], runs[hi][1], runs[j][2])]
        runs = _merge_equal(runs)
    yaw = np.unwrap(quat_to_euler(motion.root_quat[s:e])[2])
    checked = []
    for a, b, t in runs:
        ok = _goes_as_named(fwd[a:b], left[a:b], yaw[a:b], motion.fps, t, cfg)
        checked.append((a, b, t if ok else _plain(motion, s + a, s + b, text, cfg)))
    runs = _merge_equal(checked)
    return [(s + a, s + b, t) for a, b, t in runs]


DIRECTED = {"walk sideways to the left": (0.0, 1.0), "walk sideways to the right": (0.0, -1.0),
            "walk backwards": (-1.0, 0.0)}  # fmt: skip


def _goes_as_named(fwd, left, yaw, fps: float, text: str, cfg: GaitConfig) -> bool:
    """A directed span (sideways, backwards; its heading-frame velocity and unwrapped yaw per frame) must, on
    average over its frames, move that way and turn slower than ``max_turn_rate``: per-frame classes merged over a
    curving walk (lateral velocity while the heading swings) made "walk sideways" spans that turned 100 deg in
    1.5 s."""
    if text not in DIRECTED:
        return True
    d, v = DIRECTED[text], np.array([fwd.mean(), left.mean()])
    along, across = float(d @ v), abs(float(d[0] * v[1] - d[1] * v[0]))
    return along > across and abs(yaw[-1] - yaw[0]) / max(len(yaw) / fps, 1e-9) < cfg.max_turn_rate


def _plain(motion, s: int, e: int, take: str, cfg: GaitConfig) -> str:
    """What a span that fails its direction is instead: the take's text, walking pace inside a run or sprint take."""
    if take not in FAST:
        return take
    speed = np.linalg.norm(motion.root_pos[e - 1, :2] - motion.root_pos[s, :2]) / max((e - s) / motion.fps, 1e-9)
    return "walk" if speed < cfg.run_walk else take


def _class_runs(classes: np.ndarray) -> list[tuple[int, int, str]]:
    cuts = [0, *(np.flatnonzero(classes[1:] != classes[:-1]) + 1).tolist(), len(classes)]
    return [(a, b, str(classes[a])) for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]


def _merge_equal(runs: list[tuple[int, int, str]]) -> list[tuple[int, int, str]]:
    out: list[tuple[int, int, str]] = []
    for a, b, t in runs:
        if out and out[-1][2] == t:
            out[-1] = (out[-1][0], b, t)
        else:
            out.append((a, b, t))
    return out


def refine_locomotion(motion, labels, cfg: GaitConfig | None = None) -> list[tuple[int, int, str]]:
    """``labels`` with every span of a take-level locomotion text (LOCOMOTION) split into gait phrases."""
    out = []
    for s, e, t in labels:
        out.extend(gait_labels(motion, s, e, t, cfg) if t in LOCOMOTION else [(s, e, t)])
    return out

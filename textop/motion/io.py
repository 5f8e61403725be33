"""Importers and exporters between textop ``Motion`` files and the G1 formats people have.

Formats: G1 CSV (36 columns; Unitree/LAFAN1 retargets are xyzw at 30 fps), PHC/ASAP/PBHC joblib
pickles (23 or 29 DoF, xyzw), BeyondMimic/mjlab/holosoma npz, and our own npz. ``.gz`` is read
transparently. Every import resamples to 50 Hz and recomputes contacts.
"""

from __future__ import annotations

import gzip
import io
import logging
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from textop.geometry import (
    quat_conj,
    quat_mul,
    quat_to_axis_angle,
    quat_to_matrix,
    wxyz_to_xyzw,
    xyzw_to_wxyz,
)
from textop.motion.motion import Motion, MotionError, motion_from_arrays, save_motion
from textop.motion.resample import TARGET_FPS, resample
from textop.robot.g1 import BODY_NAMES, DOF23_INDEX, JOINT_NAMES, NUM_DOF

log = logging.getLogger(__name__)

FORMATS = ("auto", "csv", "pkl", "beyondmimic", "textop")
CSV_COLUMNS = 7 + NUM_DOF
DEFAULT_FPS_IN = {"csv": 30.0, "pkl": 30.0}


def _base_suffixes(path: Path) -> list[str]:
    s = [x.lower() for x in path.suffixes]
    return s[:-1] if s and s[-1] == ".gz" else s


def _read_bytes(path: Path) -> bytes:
    data = path.read_bytes()
    return gzip.decompress(data) if path.suffix.lower() == ".gz" else data


def stem(path: Path) -> str:
    name = path.name
    for suffix in (".gz", ".csv", ".pkl", ".npz", ".pickle"):
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    return name


def detect_format(path: Path) -> str | None:
    """Format of ``path`` from its extension (and npz keys); None if not a motion file we know."""
    suffixes = _base_suffixes(path)
    ext = suffixes[-1] if suffixes else ""
    if ext == ".csv":
        return "csv"
    if ext in (".pkl", ".pickle"):
        return "pkl"
    if ext == ".npz":
        try:
            with np.load(io.BytesIO(_read_bytes(path)), allow_pickle=False) as z:
                keys = set(z.files)
        except Exception:  # unreadable: let the reader report it
            return "textop"
        if {"root_pos", "root_quat", "dof_pos"} <= keys:
            return "textop"
        if "joint_pos" in keys:
            return "beyondmimic"
        return None  # e.g. SMPL/AMASS npz: human motion, retarget it first
    return None


def _upright_score(quat_wxyz: np.ndarray) -> float:
    """Mean world-z of the body z axis: ~1 for a standing robot read with the right quaternion order."""
    q = quat_wxyz / np.linalg.norm(quat_wxyz, axis=1, keepdims=True)
    return float(np.mean(quat_to_matrix(q)[:, 2, 2]))


def guess_quat_order(raw: np.ndarray, default: str) -> str:
    """Pick xyzw or wxyz by which reading keeps the root upright; ``default`` when both look alike."""
    s_xyzw = _upright_score(xyzw_to_wxyz(raw))
    s_wxyz = _upright_score(raw)
    if abs(s_xyzw - s_wxyz) < 0.05:
        return default
    order = "xyzw" if s_xyzw > s_wxyz else "wxyz"
    if order != default:
        log.info("quaternions look %s (upright score %.2f vs %.2f); use --quat to force", order, s_xyzw, s_wxyz)
    return order


def _to_wxyz(raw: np.ndarray, quat: str, default: str) -> np.ndarray:
    order = guess_quat_order(raw, default) if quat == "auto" else quat
    if order not in ("xyzw", "wxyz"):
        raise MotionError(f"--quat must be xyzw, wxyz or auto, got {quat!r}")
    return xyzw_to_wxyz(raw) if order == "xyzw" else raw


def _expand_dof(dof: np.ndarray, where: str) -> np.ndarray:
    """23-DoF (no wrists) -> 29 with the six wrist joints at 0; 29 passes through."""
    if dof.ndim != 2 or dof.shape[1] not in (23, NUM_DOF):
        raise MotionError(f"{where}: expected 23 or 29 joint columns, got shape {dof.shape}")
    if dof.shape[1] == NUM_DOF:
        return dof
    out = np.zeros((len(dof), NUM_DOF))
    out[:, DOF23_INDEX] = dof
    return out


def read_csv(path: Path, quat: str = "auto", fps_in: float | None = None) -> list[tuple[str, Motion]]:
    text = _read_bytes(path).decode("utf-8", errors="replace")
    rows = [r for r in text.splitlines() if r.strip() and not r.lstrip().startswith("#")]
    mark = next((m for m in map(_CSV_FPS_MARK.match, text.splitlines()[:3]) if m), None)
    if fps_in is None:
        if mark:
            fps_in = float(mark.group(1))
        else:
            fps_in = DEFAULT_FPS_IN["csv"]
            log.info("%s: no frame rate in the file; assuming %g fps (the G1 CSV convention; --fps-in to change)",
                     Path(path).name, fps_in)  # fmt: skip
    if not rows:
        raise MotionError("empty CSV file")
    values = []
    for i, row in enumerate(rows):
        cols = row.split(",")
        if len(cols) != CSV_COLUMNS:
            raise MotionError(
                f"row {i + 1} has {len(cols)} columns, expected {CSV_COLUMNS} "
                f"(root x,y,z, root quaternion (4), {NUM_DOF} joint angles in G1 order)"
            )
        try:
            values.append([float(c) for c in cols])
        except ValueError:
            raise MotionError(f"row {i + 1} has a non-numeric value") from None
    a = np.array(values)
    root_quat = _to_wxyz(a[:, 3:7], quat, default="xyzw")
    return [(stem(path), _raw_motion(fps_in, a[:, :3], root_quat, a[:, 7:], path))]


def _raw_motion(fps, root_pos, root_quat, dof, path: Path) -> Motion:
    """Motion at the source rate; contacts are placeholders, recomputed after resampling."""
    return Motion(
        fps=fps, root_pos=root_pos, root_quat=root_quat, dof_pos=dof,
        contacts=np.zeros((len(root_pos), 2)), source=str(path),
    )  # fmt: skip


def read_pkl(path: Path, quat: str = "auto", fps_in: float | None = None) -> list[tuple[str, Motion]]:
    """PHC/ASAP/PBHC joblib pickle {name: {root_trans_offset, root_rot (xyzw), dof, fps}}.

    Pickles can run code when loaded: import only files you trust.
    """
    import joblib

    try:
        data = joblib.load(io.BytesIO(_read_bytes(path)))
    except Exception as e:
        raise MotionError(f"cannot unpickle ({type(e).__name__}: {e})") from None
    if isinstance(data, dict) and "dof" in data:
        data = {stem(path): data}
    if not isinstance(data, dict) or not data:
        raise MotionError("expected a dict of motions {name: {root_trans_offset, root_rot, dof, fps}}")
    out = []
    for key, m in data.items():
        where = f"motion {key!r}"
        if not isinstance(m, dict):
            raise MotionError(f"{where}: expected a dict, got {type(m).__name__}")
        missing = [k for k in ("root_trans_offset", "root_rot", "dof") if k not in m]
        if missing:
            raise MotionError(f"{where}: missing {', '.join(missing)}")
        fps = fps_in or float(np.asarray(m.get("fps", DEFAULT_FPS_IN["pkl"])).reshape(-1)[0])
        root_pos = np.asarray(m["root_trans_offset"], dtype=np.float64)
        root_quat = _to_wxyz(np.asarray(m["root_rot"], dtype=np.float64), quat, default="xyzw")
        dof = _expand_dof(np.asarray(m["dof"], dtype=np.float64).reshape(len(root_pos), -1), where)
        name = stem(path) if len(data) == 1 else f"{stem(path)}_{re.sub(r'[^A-Za-z0-9_.-]+', '_', str(key))}"
        out.append((name, _raw_motion(fps, root_pos, root_quat, dof, path)))
    return out


def _reorder_joints(joint_pos: np.ndarray, names) -> np.ndarray:
    names = [str(n) for n in names]
    unknown = [n for n in names if n not in JOINT_NAMES]
    if unknown:
        raise MotionError(f"unknown joint name(s) {', '.join(unknown)}; expected G1 joints such as {JOINT_NAMES[0]}")
    missing = [n for n in JOINT_NAMES if n not in names and "wrist" not in n]
    if missing:
        raise MotionError(f"missing joint(s) {', '.join(missing)}")
    out = np.zeros((len(joint_pos), NUM_DOF))
    for j, n in enumerate(names):
        out[:, JOINT_NAMES.index(n)] = joint_pos[:, j]
    return out


def read_beyondmimic(path: Path, quat: str = "auto", fps_in: float | None = None) -> list[tuple[str, Motion]]:
    """BeyondMimic/mjlab npz: fps, joint_pos (T,29) + body_pos_w/body_quat_w (wxyz), or joint_pos (T,36)."""
    with np.load(io.BytesIO(_read_bytes(path)), allow_pickle=False) as z:
        if "joint_pos" not in z.files:
            raise MotionError("not a BeyondMimic npz (no joint_pos)")
        jp = np.asarray(z["joint_pos"], dtype=np.float64)
        fps = fps_in or float(np.asarray(z["fps"]).reshape(-1)[0]) if "fps" in z.files else fps_in
        if not fps:
            raise MotionError("no fps in file; pass --fps-in")
        if jp.ndim != 2:
            raise MotionError(f"joint_pos must be 2-D, got shape {jp.shape}")
        if jp.shape[1] == 7 + NUM_DOF or (jp.shape[1] == 7 + 23 and "body_pos_w" not in z.files):
            root_pos, root_quat, dof = jp[:, :3], jp[:, 3:7], jp[:, 7:]
        else:
            if "body_pos_w" not in z.files or "body_quat_w" not in z.files:
                raise MotionError("joint_pos has no root columns and body_pos_w/body_quat_w are missing")
            names = [str(n) for n in z["body_names"]] if "body_names" in z.files else list(BODY_NAMES)
            root = names.index("pelvis") if "pelvis" in names else 0
            root_pos, root_quat, dof = z["body_pos_w"][:, root], z["body_quat_w"][:, root], jp
        if quat == "xyzw":
            root_quat = xyzw_to_wxyz(root_quat)
        if "joint_names" in z.files:
            dof = _reorder_joints(dof, z["joint_names"])
        else:
            dof = _expand_dof(dof, "joint_pos")
    return [(stem(path), _raw_motion(fps, root_pos, root_quat, dof, path))]


def read_textop(path: Path, quat: str = "auto", fps_in: float | None = None) -> list[tuple[str, Motion]]:
    with np.load(io.BytesIO(_read_bytes(path)), allow_pickle=False) as z:
        motion = motion_from_arrays(z)
    if fps_in:
        motion = replace(motion, fps=fps_in)
    return [(stem(path), motion)]


READERS = {"csv": read_csv, "pkl": read_pkl, "beyondmimic": read_beyondmimic, "textop": read_textop}


def read_motions(path, fmt: str = "auto", quat: str = "auto", fps_in: float | None = None):
    """Read one file -> [(name, Motion at 50 Hz with recomputed contacts)]; MotionError names the file."""
    path = Path(path)
    try:
        kind = detect_format(path) if fmt == "auto" else fmt
        if kind is None:
            raise MotionError(
                "not a G1 motion file we recognise (G1 .csv, .pkl, BeyondMimic or textop .npz; "
                "human SMPL/BVH motion needs `textop retarget`)"
            )
        if kind not in READERS:
            raise MotionError(f"unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
        out = []
        for name, raw in READERS[kind](path, quat=quat, fps_in=fps_in):
            motion = resample(raw, TARGET_FPS)
            if motion is raw:  # already 50 Hz: still recompute contacts, as for every import
                motion = replace(raw, contacts=None)
                motion.validate()
            out.append((name, motion))
        return out
    except MotionError as e:
        raise MotionError(f"{path}: {e}") from None
    except (OSError, ValueError, KeyError, EOFError) as e:
        raise MotionError(f"{path}: cannot read ({type(e).__name__}: {e})") from None


def files_below(folder, suffix: str = "") -> list[Path]:
    """Every file below ``folder`` (ending in ``suffix``), sorted, through symlinked subfolders too (a
    training mix is often a folder of links, and Path.rglob skips linked folders before Python 3.13)."""
    walk = os.walk(folder, followlinks=True)
    return sorted(Path(root) / name for root, _, names in walk for name in names if name.endswith(suffix))


def find_sources(sources) -> list[Path]:
    """Expand directories (recursively) into the files whose format we recognise, sorted."""
    files = []
    for src in sources:
        src = Path(src)
        if src.is_dir():
            files += [p for p in files_below(src) if detect_format(p) is not None]
        else:
            files.append(src)
    return files


@dataclass
class ImportReport:
    written: list[Path] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    frames: int = 0


def import_motions(sources, out_dir, fmt: str = "auto", quat: str = "auto", fps_in: float | None = None,
                   progress: bool = True) -> ImportReport:  # fmt: skip
    """Import every recognised file; a bad file is reported and skipped, writing nothing for it."""
    from tqdm import tqdm

    out_dir = Path(out_dir)
    report = ImportReport()
    files = find_sources(sources)
    if not files:
        report.errors.append(f"no motion files found in {', '.join(map(str, sources))}")
    for path in tqdm(files, desc="import", unit="file", disable=not progress):
        if not path.exists():
            report.errors.append(f"{path}: no such file")
            continue
        try:
            motions = read_motions(path, fmt=fmt, quat=quat, fps_in=fps_in)
        except MotionError as e:  # reported once, in the summary
            report.errors.append(str(e))
            continue
        for name, motion in motions:
            report.written.append(save_motion(motion, out_dir / f"{name}.npz"))
            report.frames += motion.num_frames
    return report


# --- export -------------------------------------------------------------------------------------


def _angular_velocity(quat: np.ndarray, dt: float) -> np.ndarray:
    """World angular velocity from a (T, ..., 4) quaternion track (central differences)."""
    if len(quat) < 2:
        return np.zeros(quat.shape[:-1] + (3,))
    nxt = np.concatenate([quat[1:], quat[-1:]])
    prv = np.concatenate([quat[:1], quat[:-1]])
    span = np.full(len(quat), 2.0 * dt)
    span[0] = span[-1] = dt
    w = quat_to_axis_angle(quat_mul(nxt, quat_conj(prv)))
    return w / span.reshape(-1, *([1] * (w.ndim - 1)))


def to_beyondmimic(motion: Motion) -> dict[str, np.ndarray]:
    """BeyondMimic/mjlab npz arrays: joints and all 30 bodies (MuJoCo order, wxyz), world frame."""
    from textop.robot.kinematics import fk_mujoco

    if abs(motion.fps - TARGET_FPS) > 1e-9:
        motion = resample(motion, TARGET_FPS)
    dt = 1.0 / motion.fps
    body_pos, body_quat = fk_mujoco(motion.root_pos, motion.root_quat, motion.dof_pos)
    return {
        "fps": np.array([float(motion.fps)]),  # a float, as mjlab's csv_to_npz writes it
        "joint_pos": motion.dof_pos,
        "joint_vel": np.gradient(motion.dof_pos, dt, axis=0),
        "body_pos_w": body_pos,
        "body_quat_w": body_quat,
        "body_lin_vel_w": np.gradient(body_pos, dt, axis=0),
        "body_ang_vel_w": _angular_velocity(body_quat, dt),
        "joint_names": np.array(JOINT_NAMES),
        "body_names": np.array(BODY_NAMES),
    }


CSV_EXPORT_FPS = 30.0  # the rate of Unitree's / LAFAN1's G1 CSV files, which carry no rate themselves
_CSV_FPS_MARK = re.compile(r"#.*?\bfps\s*[=:]?\s*([0-9.]+)", re.IGNORECASE)


def export_motion(motion: Motion, fmt: str, out, fps: float | None = None) -> Path:
    """Write ``motion`` as BeyondMimic npz (50 Hz) or G1 CSV (36 columns, xyzw) at ``fps`` (default 30, the
    convention of G1 CSVs), with a '# ... fps' first line that ``read_csv`` reads back."""
    from textop.motion.motion import atomic_write

    out = Path(out)
    if fmt == "beyondmimic":
        arrays = to_beyondmimic(motion)

        def write(tmp):
            with open(tmp, "wb") as f:
                np.savez(f, **arrays)

    elif fmt == "csv":
        rate = float(fps or CSV_EXPORT_FPS)
        if rate <= 0:
            raise MotionError(f"--fps must be > 0, got {rate:g}")
        m = motion if abs(motion.fps - rate) < 1e-9 else resample(motion, rate, recompute_contacts=False)
        table = np.concatenate([m.root_pos, wxyz_to_xyzw(m.root_quat), m.dof_pos], axis=1)
        header = f"textop G1 motion: root x y z, root quaternion x y z w, 29 joints (G1 order); fps {rate:g}"

        def write(tmp):
            np.savetxt(tmp, table, delimiter=",", fmt="%.9g", header=header)

    else:
        raise MotionError(f"unknown export format {fmt!r}; choose beyondmimic or csv")
    return atomic_write(out, write)

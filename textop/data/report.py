"""HTML report of a built corpus: totals, label and clip-length histograms, retargeting quality table,
foot plausibility per source (optionally next to another build's), and side-by-side animations
(scaled human skeleton | G1) of a few retargeted clips."""

from __future__ import annotations

import html
import json
import logging
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

BONES = [
    ("hip_left", "knee_left"), ("knee_left", "ankle_left"), ("ankle_left", "toe_left"),
    ("hip_right", "knee_right"), ("knee_right", "ankle_right"), ("ankle_right", "toe_right"),
    ("hip_left", "hip_right"), ("hip_left", "spine"), ("hip_right", "spine"), ("spine", "neck"), ("neck", "head"),
    ("shoulder_left", "shoulder_right"), ("neck", "shoulder_left"), ("neck", "shoulder_right"),
    ("shoulder_left", "elbow_left"), ("elbow_left", "wrist_left"),
    ("shoulder_right", "elbow_right"), ("elbow_right", "wrist_right"),
]  # fmt: skip


def _bar_svg(items: list[tuple[str, float]], unit: str, width: int = 760, bar_h: int = 16) -> str:
    if not items:
        return "<p>(none)</p>"
    top = max(v for _, v in items) or 1.0
    label_w = 300
    rows = []
    for i, (name, v) in enumerate(items):
        y = i * (bar_h + 4)
        w = (width - label_w - 90) * v / top
        rows.append(
            f'<text x="{label_w - 6}" y="{y + bar_h - 4}" text-anchor="end">{html.escape(name[:48])}</text>'
            f'<rect x="{label_w}" y="{y}" width="{w:.1f}" height="{bar_h}" fill="#4a7fb5"/>'
            f'<text x="{label_w + w + 4:.1f}" y="{y + bar_h - 4}">{v:.3g} {unit}</text>'
        )
    h = len(items) * (bar_h + 4)
    return f'<svg width="{width}" height="{h}" font-size="12" font-family="sans-serif">{"".join(rows)}</svg>'


def _histogram(values: list[float], bins: int, unit: str) -> list[tuple[str, float]]:
    if not values:
        return []
    counts, edges = np.histogram(values, bins=bins)
    return [(f"{edges[i]:.0f}-{edges[i + 1]:.0f} {unit}", float(c)) for i, c in enumerate(counts)]


class _Camera:
    """Perspective projection matching MotionRenderer's free camera (distance, azimuth, elevation, fovy 45)."""

    def __init__(self, width, height, distance=3.2, azimuth=150.0, elevation=-12.0, fovy=45.0):
        self.w, self.h, self.d = width, height, distance
        az, el = np.deg2rad(azimuth), np.deg2rad(elevation)
        self.fwd = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        self.right = np.cross(self.fwd, [0, 0, 1.0])
        self.right /= np.linalg.norm(self.right)
        self.up = np.cross(self.right, self.fwd)
        self.f = 0.5 * height / np.tan(np.deg2rad(fovy) / 2)

    def project(self, pts: np.ndarray, lookat: np.ndarray) -> np.ndarray:
        eye = lookat - self.d * self.fwd
        rel = pts - eye
        z = rel @ self.fwd
        x, y = rel @ self.right, rel @ self.up
        return np.stack([self.w / 2 + self.f * x / z, self.h / 2 - self.f * y / z], axis=-1)


def _human_frame(points: dict, t: int, cam: _Camera, lookat: np.ndarray):
    from PIL import Image, ImageDraw

    img = Image.new("RGB", (cam.w, cam.h), (58, 66, 78))
    draw = ImageDraw.Draw(img)
    # floor grid
    for k in range(-6, 7):
        for a, b in (([k * 0.5, -3, 0], [k * 0.5, 3, 0]), ([-3, k * 0.5, 0], [3, k * 0.5, 0])):
            seg = cam.project(np.array([a, b]) + [lookat[0] // 0.5 * 0.5, lookat[1] // 0.5 * 0.5, 0], lookat)
            draw.line([tuple(seg[0]), tuple(seg[1])], fill=(80, 90, 104), width=1)
    for a, b in BONES:
        if a in points and b in points:
            seg = cam.project(np.stack([points[a][t], points[b][t]]), lookat)
            color = (235, 120, 80) if "left" in a or "left" in b else (240, 220, 120)
            draw.line([tuple(seg[0]), tuple(seg[1])], fill=color, width=4)
    draw.text((6, 6), "human (scaled)  orange = left", fill=(230, 230, 230))
    return np.asarray(img)


def render_side_by_side(source_file: str, out: Path, seconds: float = 4.0, fps: float = 10.0, size=(320, 280)) -> Path:
    """GIF: scaled human skeleton (left) and the retargeted G1 (right), same camera."""
    import imageio.v2 as imageio
    from PIL import Image, ImageDraw

    from textop.motion.motion import atomic_write
    from textop.motion.render import MotionRenderer
    from textop.retarget.pipeline import retarget_file

    (res,) = retarget_file(source_file)[:1]
    m, pts = res.motion, res.targets.human_points
    if res.targets.height_shift is not None:
        pts = {k: v + res.targets.height_shift[:, None] * [0, 0, 1.0] for k, v in pts.items()}
    w, h = size
    cam = _Camera(w, h)
    renderer = MotionRenderer(w, h)
    step = max(1, int(round(m.fps / fps)))
    start = 0
    idx = np.arange(start, min(m.num_frames, start + int(seconds * m.fps)), step)
    qpos = np.concatenate([m.root_pos, m.root_quat, m.dof_pos], axis=1)
    lookat = None
    frames = []
    try:
        for t in idx:
            target = np.array([m.root_pos[t, 0], m.root_pos[t, 1], 0.8])
            lookat = target if lookat is None else 0.9 * lookat + 0.1 * target
            g1 = Image.fromarray(renderer.frame(qpos[t]))
            ImageDraw.Draw(g1).text((6, 6), "G1 (retargeted)", fill=(240, 240, 240))
            frames.append(np.concatenate([_human_frame(pts, t, cam, lookat), np.asarray(g1)], axis=1))
    finally:
        renderer.close()

    def write(tmp):
        imageio.mimsave(tmp, frames, format="GIF", duration=1.0 / fps, loop=0)

    return atomic_write(out, write)


def pick_gif_clips(manifest: list[dict], n: int) -> list[dict]:
    """Retargeted clips for the animations: 'wave left hand' first, then varied labels, short ones."""
    retargeted = [e for e in manifest if e["kind"] == "retarget"]
    chosen, seen = [], set()
    prefer = ("wave left hand", "walk", "punch", "raise up both hands", "kick", "bow")
    for want in prefer:
        for e in retargeted:
            if e["text"] == want and e["name"] not in seen:
                chosen.append(e)
                seen.add(e["name"])
                break
        if len(chosen) >= n:
            break
    for e in retargeted:  # fill up with whatever else was retargeted
        if len(chosen) >= n:
            break
        if e["name"] not in seen:
            chosen.append(e)
            seen.add(e["name"])
    return chosen[:n]


def corpus_feet(corpus: Path, manifest: list[dict]) -> dict[str, dict]:
    """Per-source foot figures of a build; clips of builds older than the figures are measured from their files."""
    from textop.data.corpus import feet_by_group
    from textop.motion.contacts import foot_metrics
    from textop.motion.motion import load_motion

    for e in manifest:
        if not e.get("feet"):
            m = load_motion(corpus / e["outputs"]["clip"])
            e["feet"] = foot_metrics(m.root_pos, m.root_quat, m.dof_pos, m.fps).as_dict()
    return feet_by_group(manifest)


FOOT_COLUMNS = ["clips", "swing_clearance_cm", "swing_clearance_p10_cm", "skating_cm_s", "penetration_cm",
                "floating_pct"]  # fmt: skip


def _feet_table(feet: dict, before: dict | None) -> str:
    head = "".join(f"<th>{k}</th>" for k in FOOT_COLUMNS)
    rows = []
    for g, v in feet.items():
        for tag, row in (("", v), (" (compared build)", (before or {}).get(g))):
            if row:
                cells = "".join(
                    f"<td>{row[k]:.2f}</td>" if k != "clips" else f"<td>{row[k]}</td>" for k in FOOT_COLUMNS
                )
                rows.append(
                    f"<tr{' class=med' if not tag else ''}><td>{html.escape(g + tag)}</td><td></td>{cells}</tr>"
                )
    return f"<table><tr><th>source</th><th></th>{head}</tr>{''.join(rows)}</table>"


def write_report(corpus, out, gifs: int = 4, compare=None) -> Path:
    from textop.motion.motion import atomic_write

    corpus, out = Path(corpus), Path(out)
    if not (corpus / "manifest.json").is_file():
        raise FileNotFoundError(f"{corpus} has no manifest.json: build it with `textop data build`")
    manifest = json.loads((corpus / "manifest.json").read_text())
    summary = json.loads((corpus / "summary.json").read_text())
    feet = corpus_feet(corpus, manifest)
    assets = out.parent / f"{out.stem}_files"
    assets.mkdir(parents=True, exist_ok=True)

    gif_html = []
    for e in pick_gif_clips(manifest, gifs):
        try:
            path = render_side_by_side(e["source_file"][0], assets / f"{e['name']}.gif")
            gif_html.append(
                f'<figure><img src="{assets.name}/{path.name}" width="640"/>'
                f"<figcaption>{html.escape(e['name'])}: “{html.escape(e['text'])}”</figcaption></figure>"
            )
        except Exception as err:  # rendering needs OpenGL; the rest of the report does not
            log.warning("no animation for %s: %s", e["name"], err)
            gif_html.append(f"<p>animation of {html.escape(e['name'])} failed: {html.escape(str(err))}</p>")

    groups = "".join(
        f"<tr><td>{html.escape(g)}</td><td>{v['clips']}</td><td>{v['hours']:.3f}</td><td>{v['tracker_segments']}</td>"
        f"<td>{html.escape(v['license'])}</td></tr>"
        for g, v in summary["groups"].items()
    )
    qrows = []
    keys = ["swing_clearance_cm", "foot_skating_cm_s", "penetration_cm", "limit_violations", "ee_error_cm",
            "max_ee_error_cm", "skating_paper_rule_cm_s"]  # fmt: skip
    retargeted = [e for e in manifest if e["quality"]]
    for e in sorted(retargeted, key=lambda e: -e["quality"]["ee_error_cm"]):
        q = e["quality"]
        bad = q["foot_skating_cm_s"] >= 2 or q["penetration_cm"] >= 1 or q["limit_violations"] > 0
        qrows.append(
            f"<tr{' class=bad' if bad else ''}><td>{html.escape(e['name'])}</td><td>{html.escape(e['text'])}</td>"
            f"<td>{e['frames']}</td>" + "".join(f"<td>{q[k]:.2f}</td>" for k in keys) + "</tr>"
        )
    for e in retargeted:  # builds older than the clearance figure
        e["quality"].setdefault("swing_clearance_cm", e.get("feet", {}).get("swing_clearance_cm", float("nan")))
    med = {k: np.nanmedian([e["quality"][k] for e in retargeted]) if retargeted else float("nan") for k in keys}
    med_row = "<tr class=med><td>median</td><td></td><td></td>" + "".join(f"<td>{med[k]:.2f}</td>" for k in keys)
    before = None
    if compare:
        other = Path(compare)
        if not (other / "manifest.json").is_file():
            raise FileNotFoundError(f"--compare {other}: no manifest.json there")
        before = corpus_feet(other, json.loads((other / "manifest.json").read_text()))
    clearance_bars = _bar_svg([(g, v["swing_clearance_cm"]) for g, v in feet.items()], "cm")
    label_items = list(summary["label_hours"].items())[:40]
    lengths = _histogram([e["seconds"] for e in manifest], 20, "s")
    skipped = "".join(
        f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in summary["skipped_sources"].items()
    )
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>textop corpus report</title>
<style>body{{font-family:sans-serif;margin:24px;max-width:1400px}} table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}} td:first-child,td:nth-child(2){{text-align:left}}
tr.bad{{background:#fdd}} tr.med{{font-weight:bold;background:#eef}} figure{{display:inline-block;margin:8px}}
.scroll{{max-height:420px;overflow-y:scroll;display:inline-block}}</style></head><body>
<h1>textop corpus: {summary["clips"]} clips, {summary["hours"]:.2f} h
({summary["hours_with_mirror"]:.2f} h with mirroring)</h1>
<p>{summary["tracker_segments"]} tracker segments (100-2000 frames), {summary["labels"]} distinct labels,
built from <code>{html.escape(summary["source_folder"])}</code> in {summary["build_seconds"]} s.</p>
<h2>Sources</h2><table><tr><th>group</th><th>clips</th><th>hours</th><th>tracker segments</th>
<th>license</th></tr>{groups}</table>
<p>Not used:</p><ul>{skipped}</ul>
<h2>Human skeleton vs G1</h2>{"".join(gif_html)}
<h2>Hours per label (top 40, original clips)</h2>{_bar_svg(label_items, "h")}
<h2>Clip lengths</h2>{_bar_svg(lengths, "clips")}
<h2>Foot plausibility per source (walking/running clips: feet swinging &ge; 25 % of the frames)</h2>
{_feet_table(feet, before)}
<p>Swing clearance: the lowest sole point while the foot moves faster than 0.5 m/s (median over clips of each
clip's median and 10th percentile); a foot sliding on the floor scores 0, Unitree's LAFAN1 retargets 1.8-3.7 cm.
Definitions: <code>textop/motion/contacts.py</code>.</p>
<h3>Median swing clearance per source</h3>{clearance_bars}
<h2>Retargeting quality ({len(retargeted)} clips, worst end-effector error first; red = fails a threshold)</h2>
<div class=scroll><table><tr><th>clip</th><th>text</th><th>frames</th>{"".join(f"<th>{k}</th>" for k in keys)}</tr>
{med_row}{"".join(qrows)}</table></div>
<p>Definitions: see <code>textop/retarget/quality.py</code>. Acceptance: median skating &lt; 2 cm/s,
penetration &lt; 1 cm, zero limit violations.</p>
</body></html>"""

    def write(tmp):
        Path(tmp).write_text(doc, encoding="utf-8")

    return atomic_write(out, write)

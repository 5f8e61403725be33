"""Rendering of `textop eval report`'s results: the tables (with the paper's numbers beside ours), the plots
(matplotlib) and the Markdown + HTML pages. Reads only the results dict, so a results.json renders again."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from textop.motion.motion import atomic_write

GEN_METRICS = ("FID", "Diversity", "R@1", "R@2", "R@3", "MM-Dist")
TRANS_METRICS = ("FID", "Diversity", "PJ", "AUJ")
FOOT_METRICS = ("swing clr.", "swing p10", "skate", "penetr.", "float %")
FOOT_HEAD = tuple(f"feet {k}" for k in FOOT_METRICS)
TRACK_METRICS = ("succ", "g_mpjpe", "mpjpe", "e_acc", "e_vel")
TRACK_HEAD = ("Succ", "g-MPJPE", "MPJPE", "E_acc", "E_vel")

# The paper's tables (BABEL-trained evaluator on its AMASS-derived G1 data; ours differ in both).
PAPER_REPRESENTATION = {
    "Dataset": ([0.000, 9.150, 0.357, 0.556, 0.684, 3.729], [0.000, 8.138, 0.005, 0.000]),
    "DART+Retarget": ([4.837, 8.012, 0.230, 0.372, 0.486, 5.746], [5.249, 7.939, 0.007, 0.123]),
    "BeyondMimic": ([20.550, 5.930, 0.134, 0.231, 0.320, 7.578], [41.414, 4.209, 0.077, 0.231]),
    "HumanML3D": ([6.599, 8.236, 0.197, 0.344, 0.453, 6.292], [9.310, 7.676, 0.134, 0.340]),
    "RobotMDM": ([5.134, 8.210, 0.262, 0.427, 0.556, 5.076], [6.514, 7.602, 0.032, 0.150]),
    "TextOp": ([3.072, 9.220, 0.300, 0.481, 0.607, 4.272], [3.238, 8.226, 0.015, 0.125]),
}
PAPER_TRACK_GENERATED = {  # TextOp-M+G (generated text streams, MuJoCo sim2sim)
    "TextOp-M+G": ([0.993, 113.552, 34.665, 1.906, 4.872], [3.454, 8.386, 0.273, 0.453, 0.574, 4.645]),
    "TextOp-M": ([0.992, 130.532, 34.526, 1.935, 4.979], [3.615, 8.381, 0.281, 0.452, 0.575, 4.648]),
}
PAPER_TRACK_DATASET = {"TextOp-M+G (SnapMoGen)": [0.814, 394.705, 79.057, 0.892, 3.859],
                       "TextOp-M (SnapMoGen)": [0.823, 340.145, 74.761, 0.960, 4.020]}  # fmt: skip


def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, (list, tuple)):
        m, c = v
        if not np.isfinite(m):
            return "–"
        return f"{m:.{digits}f}" + (f" ± {c:.{digits}f}" if np.isfinite(c) else "")
    return "–" if not np.isfinite(v) else f"{v:.{digits}f}"


def _paper(values) -> list[str]:
    return [f"*{v:.3f}*" for v in values]


def _feet(d: dict | None) -> list[str]:
    """The foot columns of a row (``d``: figures by FOOT_METRICS name; None: a row without them)."""
    return [_fmt(d.get(k), 2) for k in FOOT_METRICS] if d is not None else ["–"] * len(FOOT_METRICS)


def _track_cells(o: dict) -> list[str]:
    return [_fmt(o[k], 3 if k == "succ" else 1) for k in TRACK_METRICS]


def tables(results: dict) -> list[tuple[str, list[str], list[list[str]], str]]:
    """(title, header, rows, caption) of every table; rows in Markdown cell syntax."""
    out = []
    g = results["generation"]
    head = ["Method", *[f"seg {k}" for k in GEN_METRICS], *[f"trans {k}" for k in TRANS_METRICS],
            *FOOT_HEAD]  # fmt: skip
    rows = []

    def cells(res: dict) -> list[str]:
        return [*[_fmt(res["segment"].get(k)) for k in GEN_METRICS], *[_fmt(res["transition"].get(k)) for k in
                TRANS_METRICS], *_feet(res["segment"])]  # fmt: skip

    if g["dataset"]:
        rows.append(["Dataset (ours, real vs real)", *cells(g["dataset"])])
    for name, res in g["methods"].items():
        rows.append([name, *cells(res)])
    for name, (seg, tr) in PAPER_REPRESENTATION.items():
        rows.append([f"*paper: {name}*", *_paper(seg), *_paper(tr), *_feet(None)])
    counts = next(iter(g["methods"].values()))["counts"]
    out.append(("Generation and representation ablation", head, rows,
                f"Segment protocol on {counts.get('segments')} validation segments (<= 200 frames), transition "
                f"protocol on {counts.get('transitions')} text switches (±15 frames); mean ± 95 % CI over "
                f"{results['config']['replications']} seeds. Feet (segments; cm, cm/s, %): median over motions of "
                "the lowest sole point while the foot moves (swing clr., p10), skating of soles on the floor, "
                "penetration, and frames with both feet in the air (textop/motion/contacts.py); the dataset row's "
                "are the real segments'. Italic rows: the paper's numbers (its data and BABEL evaluator — compare "
                "relations such as generated vs real R@3, not values)."))  # fmt: skip
    if "tracking_dataset" in results:
        t = results["tracking_dataset"]
        rows = []
        for ctrl, res in t["controllers"].items():
            for key, label in (("dr_off", "DR off"), ("dr_on", "DR on")):
                feet = res[key].get("feet", {})
                for cat, o in [("all", res[key]["overall"]), *sorted(res[key]["categories"].items())]:
                    foot = _feet(feet if cat == "all" else None)
                    rows.append([f"{ctrl}: {cat} ({label})", *_track_cells(o), _fmt(o["falls"], 1), *foot])
        for name, v in PAPER_TRACK_DATASET.items():
            rows.append([f"*paper: {name}*", *_paper(v), "–", *_feet(None)])
        out.append(("Tracking on dataset motions", ["Controller: motions", *TRACK_HEAD, "falls",
                                                    *FOOT_HEAD], rows,
                    f"{t['windows']} windows of {t['window_s']:g} s from the labelled motions; errors in mm "
                    "(E_vel mm/frame, E_acc mm/frame²); feet of the executed motion over all windows, as in the "
                    "generation table. tracker: our PPO policy; hybrid: legs and waist from the "
                    "pretrained locomotion prior, arms on the reference."))  # fmt: skip
    if "tracking_generated" in results:
        t = results["tracking_generated"]
        rows = []
        for ctrl, res in t["controllers"].items():
            for key, label in (("dr_off", "DR off"), ("dr_on", "DR on")):
                o, q = res[key]["overall"], res[key]["quality"]
                rows.append([f"{ctrl} ({label})", *_track_cells(o), *[_fmt(q.get(k)) for k in GEN_METRICS],
                             *_feet(q)])  # fmt: skip
        for name, (tr, q) in PAPER_TRACK_GENERATED.items():
            rows.append([f"*paper: {name}*", *_paper(tr), *_paper(q), *_feet(None)])
        out.append(
            (
                "Tracking on generated motions",
                ["Controller", *TRACK_HEAD, *GEN_METRICS, *FOOT_HEAD],
                rows,
                f"{t['streams']} text streams of {t['stream_s']:g} s per seed (texts from the training labels, "
                "durations proportional to their spans), the same streams for every controller; motion quality and "
                "foot figures (as in the generation table) of the executed motion per text span.",
            )
        )
    if "executed" in results:
        e = results["executed"]
        rows = []
        for ctrl, res in e["controllers"].items():
            for behaviour, r in res["table"].items():
                rows.append([f"{ctrl}: {behaviour}", str(r["n"]), f"{100 * r['robot']:.1f}",
                             f"{100 * r['reference']:.1f}", str(r["falls"]), _fmt(r["travel_median_m"], 2),
                             _fmt(r["travel_max_m"], 2), _fmt(r["wrist_error_median_m"], 3)])  # fmt: skip
        out.append(("Executed commands", ["Controller: behaviour", "n", "robot %", "reference %", "falls",
                                          "travel median m", "travel max m", "wrist err m"], rows,
                    f"{e['phrasings']} phrasings of {e['vocabulary']} typed into one scripted run per seed "
                    f"({e['seeds']} seeds), 5 s each after 3 s of stand, judged on the simulated robot and on its "
                    "reference (textop.eval.behaviour; bench/robot.py prints the same table); travel: the robot's "
                    "during stationary commands; wrist err: held gesture wrist height, robot minus reference; falls in "
                    "each whole run, the stands between included: " + ", ".join(f"{c} {r['falls_in_run']}" for c, r in
                                                         e["controllers"].items()) + "."))  # fmt: skip
    return out


def plots(results: dict, out: Path) -> list[tuple[str, str]]:
    from textop.plots import pyplot

    plt = pyplot()

    made = []

    def save(fig, name: str, caption: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        made.append((name, caption))

    g = results["generation"]
    names = list(g["methods"])
    keys = [("segment", "FID"), ("segment", "R@3"), ("segment", "MM-Dist"), ("transition", "PJ"),
            ("transition", "AUJ")]  # fmt: skip
    fig, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.2))
    for ax, (part, k) in zip(axes, keys, strict=True):
        labels, vals, errs = [], [], []
        for n in ["Dataset", *names]:
            src = g["dataset"] if n == "Dataset" else g["methods"][n]
            v = (src or {}).get(part, {}).get(k)
            if v is not None and np.isfinite(v[0]):
                labels.append(n)
                vals.append(v[0])
                errs.append(v[1])
        ax.bar(
            range(len(vals)),
            vals,
            yerr=errs,
            capsize=3,
            color=["#888"] + ["C0", "C1", "C2", "C3", "C4"][: len(vals) - 1],
        )
        ax.set_xticks(range(len(vals)), labels, rotation=30, ha="right", fontsize=8)
        ax.set_title(f"{part} {k}", fontsize=9)
    save(fig, "generation_bars.png", "Generation metrics per method (bars: mean, whiskers: 95 % CI).")
    feet = [("swing clr.", "swing clearance (cm)"), ("skate", "skating (cm/s)"), ("float %", "both feet up (%)")]
    fig, axes = plt.subplots(1, len(feet), figsize=(3.2 * len(feet), 3.2))
    for ax, (k, title) in zip(axes, feet, strict=True):
        rows = [(n, (g["dataset"] if n == "Dataset" else g["methods"][n] or {}).get("segment", {}).get(k))
                for n in ["Dataset", *names] if n != "Dataset" or g["dataset"]]  # fmt: skip
        rows = [(n, v) for n, v in rows if v is not None and np.isfinite(v[0])]
        ax.bar(range(len(rows)), [v[0] for _, v in rows], yerr=[v[1] for _, v in rows], capsize=3,
               color=["#888" if n == "Dataset" else f"C{i}" for i, (n, _) in enumerate(rows)])  # fmt: skip
        ax.set_xticks(range(len(rows)), [n for n, _ in rows], rotation=30, ha="right", fontsize=8)
        ax.set_title(title, fontsize=9)
    save(fig, "generation_feet.png", "Foot plausibility of generated vs real segments (a shuffle scores ~0 cm).")
    if g.get("jerk_curves"):
        fig, ax = plt.subplots(figsize=(6, 3.2))
        for n, curve in g["jerk_curves"].items():
            x = np.arange(len(curve)) - len(curve) / 2
            ax.plot(x, curve, label=n, color="k" if n == "Dataset" else None, lw=2 if n == "Dataset" else 1.2)
        if "j_avg" in g:
            ax.axhline(g["j_avg"], ls=":", color="gray", label="dataset jerk level")
        ax.axvline(0, color="gray", lw=0.5)
        ax.set_xlabel("frame relative to the text switch")
        ax.set_ylabel("max joint jerk")
        ax.legend(fontsize=8)
        save(fig, "transition_jerk.png", "Jerk around text switches: generated vs dataset.")
    curves = []
    for sec, label in (("tracking_dataset", "dataset"), ("tracking_generated", "generated")):
        for ctrl, res in results.get(sec, {}).get("controllers", {}).items():
            for key in ("dr_off", "dr_on"):
                curves.append((f"{ctrl}, {label}, {key.replace('_', ' ')}", res[key]["error_curve"]))
    if curves:
        fig, ax = plt.subplots(figsize=(6, 3.2))
        for n, c in curves:
            ax.plot(np.arange(len(c)) / 50.0, c, label=n)
        ax.axhline(300, ls=":", color="gray", label="failure threshold (0.3 m)")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("root-relative link error (mm)")
        ax.legend(fontsize=8)
        save(fig, "tracking_error.png", "Tracking error over time, mean over the clips still running.")
    return made


def _md_table(head, rows) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _html_cell(c: str) -> str:
    if c.startswith("*") and c.endswith("*"):
        return f"<td class='paper'>{html.escape(c.strip('*'))}</td>"
    return f"<td>{html.escape(c)}</td>"


def write_report(results: dict, out: Path) -> None:
    tabs = tables(results)
    figs = plots(results, out)
    intro = (f"Command: `{results['command']}` (seed {results['config']['seed']}, "
             f"{results['config']['replications']} replications). Data: `{results['data']}` "
             f"({results['train_motions']} train / {results['val_motions']} validation motions). "
             f"Wall time {results['seconds'] / 60:.1f} min.")  # fmt: skip
    note = "; ".join(results.get("tracking_note", []))
    md = ["# textop evaluation report", "", intro, ""]
    if note:
        md += [f"Tracking rows skipped: {note}", ""]
    for title, head, rows, caption in tabs:
        md += [f"## {title}", "", _md_table(head, rows), "", caption, ""]
    for f, caption in figs:
        md += [f"![{caption}]({f})", "", caption, ""]
    atomic_write(out / "report.md", lambda tmp: Path(tmp).write_text("\n".join(md)))
    body = [f"<h1>textop evaluation report</h1><p>{html.escape(intro)}</p>"]
    if note:
        body.append(f"<p class='warn'>Tracking rows skipped: {html.escape(note)}</p>")
    for title, head, rows, caption in tabs:
        body.append(f"<h2>{html.escape(title)}</h2><table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head)
                    + "</tr>" + "".join("<tr>" + "".join(_html_cell(c) for c in r) + "</tr>" for r in rows)
                    + f"</table><p class='cap'>{html.escape(caption)}</p>")  # fmt: skip
    for f, caption in figs:
        body.append(f"<figure><img src='{f}' alt='{html.escape(caption)}'><figcaption>{html.escape(caption)}"
                    "</figcaption></figure>")  # fmt: skip
    style = ("body{font-family:sans-serif;max-width:1400px;margin:2em auto;color:#222}table{border-collapse:collapse;"
             "font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px;text-align:right}td:first-child,th:first-child"
             "{text-align:left}td.paper{color:#777;font-style:italic}.cap{color:#555;font-size:13px}"
             "img{max-width:100%}.warn{color:#a40}")  # fmt: skip
    page = f"<!doctype html><meta charset='utf-8'><title>textop report</title><style>{style}</style>" + "".join(body)
    atomic_write(out / "report.html", lambda tmp: Path(tmp).write_text(page))

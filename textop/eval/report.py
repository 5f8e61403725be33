"""`textop eval report`: the paper's generation, representation and tracking tables on our models and data.

Sections (each a function returning plain dicts, so the JSON is the source of every table):
- generation: segment and transition protocols (``textop.eval.protocols``) for our generator and every
  ablation model, with the real-vs-real "Dataset" row;
- tracking on dataset motions: 10-s windows of the labelled motions, DR off and on, per motion category;
- tracking on generated motions: 20-s text streams sampled from the training labels (durations
  proportional to their spans, the paper's augmentation protocol), tracked with DR off and on, plus the
  motion quality (FID, R@k, MM-Dist) of what the robot executed.
Then Markdown + HTML with the paper's numbers beside ours (a different dataset and evaluator: compare
relations, not values) and plots (``textop.eval.report_render``). Every number is a mean and 95 % CI over
replications with fixed seeds.
"""

from __future__ import annotations

import json
import logging
import shlex
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from textop.bundled import ASSETS
from textop.eval import metrics as M
from textop.eval.protocols import FOOT_KEYS, foot_scores
from textop.eval.report_render import GEN_METRICS, TRACK_METRICS, write_report
from textop.motion.motion import Motion, atomic_write

log = logging.getLogger(__name__)

# Outside the report folder, so a report can be shared without copies of the (licensed) motion data.
DEFAULT_DATA_CACHE = Path("data") / "corpus"  # the README's `textop data build` destination


@dataclass
class ReportConfig:
    out: str
    data: str | None = None  # labelled motions (textop .npz); None: the corpus clips, built from ../shared
    generator: str | None = None  # None everywhere: the bundled model
    evaluator: str | None = None
    policy: str | None = None
    controllers: tuple[str, ...] = ("tracker", "hybrid")  # a tracking row per controller (those installed)
    ablation: list[str] | None = None  # NAME=MODEL.pt; None: the bundled ablation models (bundled_ablations)
    replications: int = 3
    seed: int = 0
    max_segments: int = 64
    window_s: float = 10.0
    max_windows: int = 32
    stream_s: float = 20.0
    streams: int = 8
    threads: int = 2
    # behaviour<TAB>phrase file typed into the runtime per controller ("executed commands"); None: the repository's
    # bench/vocabulary_heldout.tsv when it is there; "" : no such section
    vocabulary: str | None = None


# --- data -------------------------------------------------------------------------------------------
def prepare_default_data(cache: Path) -> Path:
    """The labelled corpus's clips (what the bundled generator and evaluator are trained on), built once
    from ../shared into ``cache`` by ``textop data build`` (cached: a rebuild redoes only what changed)."""
    from textop.data.corpus import build_corpus

    clips = cache / "clips"
    if clips.is_dir() and any(clips.rglob("*.npz")):
        return clips
    here = Path.cwd().resolve()
    src = next((c for c in (p / "shared" / "data" for p in (here, *here.parents)) if c.is_dir()), None)
    if src is None:
        raise FileNotFoundError(
            "no --data given and no ../shared/data to build the corpus from; pass --data FOLDER of labelled "
            ".npz motions (e.g. `textop data build --from SRC --out data/corpus` then data/corpus/clips)"
        )
    log.info("building the labelled corpus from %s into %s (once, ~7 min)", src, cache)
    build_corpus(src, cache)
    return clips


def load_split(data: Path, val_fraction: float) -> tuple[list[Motion], list[Motion]]:
    from textop.data.primitives import load_motion_folder, split_by_source

    motions = [m for m in load_motion_folder(data) if m.labels]
    if not motions:
        raise ValueError(f"no labelled motions in {data}")
    return split_by_source(motions, val_fraction)


# --- generation ---------------------------------------------------------------------------------------
def _ci(d: dict) -> dict:
    return {k: [float(v[0]), float(v[1])] for k, v in d.items()}


def generation_section(models: dict, evaluator, val: list[Motion], cfg: ReportConfig) -> dict:
    from textop.eval.protocols import evaluate_generation
    from textop.generator.stream import StreamingGenerator

    out = {"methods": {}, "dataset": None, "jerk_curves": {}}
    for name, model in models.items():
        t0 = time.perf_counter()
        gen = model if hasattr(model, "step") else StreamingGenerator(model, seed=cfg.seed)  # DART+Retarget: ready
        res = evaluate_generation(gen, evaluator, val, replications=cfg.replications, seed=cfg.seed,
                                  max_segments=cfg.max_segments, progress=True)  # fmt: skip
        out["methods"][name] = {"segment": _ci(res.segment), "transition": _ci(res.transition),
                                "counts": res.counts, "seconds": round(time.perf_counter() - t0, 1)}  # fmt: skip
        if out["dataset"] is None:
            out["dataset"] = {"segment": _ci(res.dataset_segment), "transition": _ci(res.dataset_transition)}
        if res.jerk_curves:
            out["jerk_curves"][name] = res.jerk_curves["generated"].tolist()
            out["jerk_curves"]["Dataset"] = res.jerk_curves["dataset"].tolist()
            out["j_avg"] = float(res.jerk_curves["j_avg"])
        log.info("generation %s: %s", name, {k: round(v[0], 3) for k, v in out["methods"][name]["segment"].items()})
    return out


# --- tracking -------------------------------------------------------------------------------------------
def _category(m: Motion) -> str:
    """The motion's main action: the first word of its most frequent non-stand text, so style variants
    ("bow sadly", "bow tiredly") share one row (leading "do"/articles skipped)."""
    texts = [t for _, _, t in m.labels if t != "stand"]
    if not texts:
        return "stand"
    words = max(set(texts), key=texts.count).split()
    return next((w for w in words if w not in ("do", "a", "the", "an")), words[0])


def dataset_windows(motions: list[Motion], window_s: float, max_windows: int, seed: int) -> list[tuple[str, Motion]]:
    """Consecutive ``window_s`` windows of every clip, at most ``max_windows`` spread over categories."""
    from textop.tracker.evaluate import windows

    items = windows([(f"{_category(m)}|{m.source or i}", m) for i, m in enumerate(motions)], window_s,
                    min_s=window_s * 0.5)  # fmt: skip
    if len(items) <= max_windows:
        return items
    by_cat: dict[str, list] = {}
    for it in items:
        by_cat.setdefault(it[0].split("|")[0], []).append(it)
    rng = np.random.default_rng(seed)
    picked, cats = [], sorted(by_cat)
    while len(picked) < max_windows and any(by_cat.values()):
        for c in cats:
            if by_cat[c] and len(picked) < max_windows:
                picked.append(by_cat[c].pop(int(rng.integers(len(by_cat[c])))))
    return picked


def _error_curve(results) -> list[float]:
    """Mean root-relative link error (mm) per frame over the clips still running."""
    longest = max(len(p) for _, p, _, _ in results)
    acc, cnt = np.zeros(longest), np.zeros(longest)
    for _, p, r, _ in results:
        d = np.linalg.norm((p - p[:, :1]) - (r - r[:, :1]), axis=-1).mean(axis=1) * 1000.0
        acc[: len(d)] += d
        cnt[: len(d)] += 1
    return (acc / np.maximum(cnt, 1)).tolist()


def track(policy, clips: list[tuple[str, Motion]], dr: bool, seed: int) -> tuple[dict, dict, list, list]:
    """(overall metrics, per-category metrics, error curve, executed qpos per clip)."""
    from textop.tracker import metrics as TM
    from textop.tracker.evaluate import run_policy

    results, qpos, _ = run_policy(policy, clips, dr=dr, seed=seed)
    per = [TM.clip_metrics(p, r, fell) for _, p, r, fell in results]
    cats: dict[str, list] = {}
    for (name, *_), c in zip(results, per, strict=True):
        cats.setdefault(name.split("|")[0], []).append(c)
    return TM.summarize(per), {k: TM.summarize(v) for k, v in cats.items()}, _error_curve(results), qpos


def _summarise_reps(reps: list[dict]) -> dict:
    return {k: list(M.mean_ci([r[k] for r in reps])) for k in (*TRACK_METRICS, "falls", "clips")}


def tracking_dataset_section(drivers: dict, motions: list[Motion], cfg: ReportConfig) -> dict:
    from textop.tracker.evaluate import executed_motion

    clips = dataset_windows(motions, cfg.window_s, cfg.max_windows, cfg.seed)
    out: dict = {"windows": len(clips), "window_s": cfg.window_s, "controllers": {}}
    for name, driver in drivers.items():
        res = out["controllers"][name] = {}
        for dr in (False, True):
            reps, cats, curve, feet = [], {}, None, []
            for r in range(cfg.replications if dr else 1):  # without DR the rollout is deterministic
                overall, per_cat, curve_r, qpos = track(driver, clips, dr, cfg.seed + r)
                reps.append(overall)
                feet.append(foot_scores([executed_motion(q) for q in qpos if len(q) > 1]))
                for k, v in per_cat.items():
                    cats.setdefault(k, []).append(v)
                curve = curve_r if curve is None else curve
            key = "dr_on" if dr else "dr_off"
            res[key] = {"overall": _summarise_reps(reps), "error_curve": curve,
                        "categories": {k: _summarise_reps(v) for k, v in cats.items()},
                        "feet": {k: list(M.mean_ci([f[k] for f in feet])) for k in FOOT_KEYS}}  # fmt: skip
            log.info("tracking dataset, %s, DR %s: %s", name, "on" if dr else "off",
                     {k: round(v[0], 3) for k, v in res[key]["overall"].items()})  # fmt: skip
    return out


def sample_stream(train: list[Motion], seconds: float, rng: np.random.Generator) -> list[tuple[str, float]]:
    """Texts drawn from the training label spans, each lasting in proportion to its span, totalling ``seconds``."""
    spans = [(t, (e - s) / m.fps) for m in train for s, e, t in m.labels if e - s >= 25]
    if not spans:
        raise ValueError("no label spans of at least 0.5 s in the training motions")
    texts = {t for t, _ in spans}
    picked, total = [], 0.0
    while total < seconds:
        t, d = spans[int(rng.integers(len(spans)))]
        d = float(np.clip(d, 1.0, seconds / 2))
        if picked and picked[-1][0] == t and len(texts) > 1:
            continue
        picked.append((t, d))
        total += d
    scale = seconds / total
    return [(t, d * scale) for t, d in picked]


def tracking_generated_section(drivers: dict, model, evaluator, train: list[Motion], val: list[Motion],
                               cfg: ReportConfig) -> dict:  # fmt: skip
    """Every controller tracks the same generated streams."""
    from textop.eval.protocols import segments
    from textop.generator.schedule import generate_schedule
    from textop.generator.stream import StreamingGenerator
    from textop.motion.features import motion_to_features

    real_segs = segments(val)
    real_emb = evaluator.embed_motions([motion_to_features(s.motion)[0] for s in real_segs])
    runs = {n: {k: {"reps": [], "quality": [], "curves": []} for k in ("dr_off", "dr_on")} for n in drivers}
    for r in range(cfg.replications):
        seed = cfg.seed + r
        rng = np.random.default_rng(seed)
        gen = StreamingGenerator(model, seed=seed)
        clips = [(f"stream{k}", generate_schedule(gen, sample_stream(train, cfg.stream_s, rng))[0])
                 for k in range(cfg.streams)]  # fmt: skip
        for name, driver in drivers.items():
            for key, dr in (("dr_off", False), ("dr_on", True)):
                overall, _, curve, qpos = track(driver, clips, dr, seed)
                runs[name][key]["reps"].append(overall)
                runs[name][key]["curves"].append(curve)
                runs[name][key]["quality"].append(_executed_quality(evaluator, clips, qpos, real_emb, seed))
    out: dict = {"streams": cfg.streams, "stream_s": cfg.stream_s, "controllers": {}}
    for name, by_dr in runs.items():
        res = out["controllers"][name] = {}
        for key, run in by_dr.items():
            quality = run["quality"]
            res[key] = {"overall": _summarise_reps(run["reps"]), "error_curve": run["curves"][0],
                        "quality": {k: list(M.mean_ci([q[k] for q in quality])) for k in quality[0]}}  # fmt: skip
            log.info("tracking generated, %s, %s: %s", name, key,
                     {k: round(v[0], 3) for k, v in res[key]["overall"].items()})  # fmt: skip
    return out


def _executed_quality(evaluator, clips, qpos, real_emb, seed) -> dict:
    """FID/Diversity/R@k/MM-Dist and the foot figures of what the robot did, cut into each text's span (<= 200
    frames)."""
    from textop.motion.features import motion_to_features
    from textop.tracker.evaluate import executed_motion

    feats, texts, spans = [], [], []
    for (_, ref), q in zip(clips, qpos, strict=True):
        done = executed_motion(q, ref.fps)
        for s, e, t in ref.labels:
            e = min(e, done.num_frames, s + 201)
            if e - s >= 30:
                spans.append(done.slice(s, e))
                feats.append(motion_to_features(spans[-1])[0])
                texts.append(t)
    if len(feats) < 2:
        return {k: float("nan") for k in (*GEN_METRICS, *FOOT_KEYS)}
    emb = evaluator.embed_motions(feats)
    temb = evaluator.embed_texts(texts)
    res = {"FID": M.fid(real_emb, emb), "Diversity": M.diversity(emb, seed=seed), "MM-Dist": M.mm_dist(temb, emb)}
    if len(texts) >= M.R_PRECISION_BATCH:
        r = M.r_precision(temb, emb, seed=seed)
        res.update({"R@1": float(r[0]), "R@2": float(r[1]), "R@3": float(r[2])})
    else:
        res.update({"R@1": float("nan"), "R@2": float("nan"), "R@3": float("nan")})
    return res | foot_scores(spans)


# --- orchestration ----------------------------------------------------------------------------------------
ABLATION_DIR = ASSETS / "ablations"


def bundled_ablations() -> list[str]:
    """NAME=MODEL.pt of the representation ablation models shipped with the package (equal training budget,
    see their README), so a clean checkout's report has the ablation rows; [] where none are shipped."""
    index = ABLATION_DIR / "ablations.json"
    if not index.is_file():
        return []
    return [f"{name}={ABLATION_DIR / file}" for name, file in json.loads(index.read_text()).items()]


def _load_models(cfg: ReportConfig) -> dict:
    """Generators by name; an ablation model trained on a human skeleton (its saved config says so) comes
    back as the DART+Retarget baseline, a ready streaming generator that retargets its output to the G1."""
    from textop.baselines.dart_retarget import DartRetargetGenerator, is_human_model
    from textop.generator.model import MotionGenerator, bundled_model_path

    models = {"Ours": MotionGenerator.load(cfg.generator or bundled_model_path())}
    for spec in bundled_ablations() if cfg.ablation is None else cfg.ablation:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise ValueError(f"--ablation expects NAME=MODEL.pt, got {spec!r}")
        model = MotionGenerator.load(path)
        models[name] = DartRetargetGenerator(model, seed=cfg.seed) if is_human_model(model) else model
    return models


class Stages:
    """The report's outer progress: a bar of its stages (each stage's own bars run below it) and a log line per
    stage with the time it took."""

    def __init__(self, names: list[str]):
        from tqdm import tqdm

        self.names, self.k, self.t0 = names, -1, time.perf_counter()
        self.bar = tqdm(total=len(names), desc="report", unit="stage", position=0, leave=True)

    def _finish(self) -> None:
        if self.k >= 0:
            self.bar.update(1)
            log.info("stage %d/%d (%s) took %.1f min", self.k + 1, len(self.names), self.names[self.k],
                     (time.perf_counter() - self.t0) / 60)  # fmt: skip

    def next(self) -> None:
        self._finish()
        self.k, self.t0 = self.k + 1, time.perf_counter()
        self.bar.set_description_str(f"report, stage {self.k + 1}/{len(self.names)}: {self.names[self.k]}")
        log.info("stage %d/%d: %s", self.k + 1, len(self.names), self.names[self.k])

    def close(self) -> None:
        self._finish()
        self.bar.close()


def run_report(cfg: ReportConfig, argv: list[str] | None = None) -> Path:
    """Compute every section, write results.json, report.md, report.html and plots into ``cfg.out``."""
    import torch

    from textop.eval.evaluator import Evaluator
    from textop.robot import AssetNotFoundError
    from textop.tracker.evaluate import make_driver

    torch.set_num_threads(max(1, cfg.threads))
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    data = Path(cfg.data) if cfg.data else prepare_default_data(DEFAULT_DATA_CACHE)
    models = _load_models(cfg)
    ours = models["Ours"]
    train, val = load_split(data, ours.config.data.val_fraction)
    log.info("data %s: %d train / %d validation motions", data, len(train), len(val))
    evaluator = Evaluator.load(cfg.evaluator)
    results: dict = {"config": asdict(cfg), "command": _command(argv), "data": str(data),
                     "train_motions": len(train), "val_motions": len(val)}  # fmt: skip
    drivers = {}
    for name in cfg.controllers:
        try:
            drivers[name] = make_driver(name, cfg.policy)
        except (FileNotFoundError, ValueError, AssetNotFoundError) as e:
            log.warning("no tracking rows for the %s controller: %s", name, e)
            results.setdefault("tracking_note", []).append(f"{name}: {e}")
    stages = Stages(["generation", *(["tracking on dataset motions", "tracking on generated motions",
                                      "executed commands"] if drivers else []), "writing the report"])  # fmt: skip
    stages.next()
    results["generation"] = generation_section(models, evaluator, val, cfg)
    if drivers:
        if "tracker" in drivers:
            results["policy"] = str(drivers["tracker"].path)
        stages.next()
        results["tracking_dataset"] = tracking_dataset_section(drivers, train + val, cfg)
        stages.next()
        results["tracking_generated"] = tracking_generated_section(drivers, ours, evaluator, train, val, cfg)
        stages.next()
        executed = executed_section(cfg, list(drivers))
        if executed is not None:
            results["executed"] = executed
    stages.next()
    results["seconds"] = round(time.perf_counter() - t_start, 1)
    text = json.dumps(results, indent=1, default=float)
    atomic_write(out / "results.json", lambda tmp: Path(tmp).write_text(text))
    write_report(results, out)
    stages.close()
    log.info("report in %s (%.1f min)", out, results["seconds"] / 60)
    return out / "report.html"


def default_vocabulary() -> Path | None:
    """The held-out phrasings of the robot benchmark (bench/vocabulary_heldout.tsv), when run from a checkout."""
    path = Path(__file__).resolve().parents[2] / "bench" / "vocabulary_heldout.tsv"
    return path if path.is_file() else None


def executed_section(cfg: ReportConfig, controllers: list[str]) -> dict | None:
    """What the robot executes of typed phrasings, per runtime controller, next to its reference (as bench/robot.py:
    textop.eval.executed), seeds 0..replications-1."""
    from textop.eval.behaviour import read_vocabulary
    from textop.eval.executed import run_script, table

    path = default_vocabulary() if cfg.vocabulary is None else (Path(cfg.vocabulary) if cfg.vocabulary else None)
    if path is None:
        return None
    rows = read_vocabulary(path)
    out: dict = {"vocabulary": str(path), "phrasings": len(rows), "seeds": cfg.replications, "controllers": {}}
    for name in controllers:
        results, falls = [], 0
        for seed in range(cfg.replications):
            res, summary = run_script(rows, seed=cfg.seed + seed, controller=name, model=cfg.generator,
                                      policy=cfg.policy if name == "tracker" else None)  # fmt: skip
            results += res
            falls += len(summary["falls"])
        out["controllers"][name] = {"table": table(results), "falls_in_run": falls}
    return out


def _command(argv) -> str:
    args = sys.argv[1:] if argv is None else argv
    return "textop " + " ".join(shlex.quote(a) for a in args)

"""Heading calibration: each text turns, on average, as fast as its training data does.

The bundled model drifts on texts whose data do not turn: from the default pose `walk backwards` turned -32 deg/s
on average (its mirrored data: 0), `wave right hand` -10, `walk sideways to the right` +24 (data +9). Guidance
multiplies a small asymmetry of the denoiser, and the history carries each primitive's turn into the next (the
closed loop answers a correction by 1.2-2.4 times its size), so 4 s of `walk backwards` curve 115 deg.

``fit_heading_bias`` measures, per training text, the model's mean yaw step over 12 seeds (stand 1 s, then the
text 8 s) against the data's (every span of the text and of its mirror image, on the canonical side) and solves
for the constant per-frame yaw offset that makes the two agree: two measurements with the same noise and a secant
step through the closed loop. A text whose mean drift is within two standard errors of the seeds' wander gets no
offset: there an estimate of noise would itself become a drift (a 4-s fit without this rule gave `run` a +4 deg/s
offset, and a minute of `run` then turned 140-420 deg, against -35 to +244 uncalibrated). ``StreamingGenerator``
subtracts the offset from the yaw steps of every primitive it samples for the text, before they become the next
primitive's history. Only the heading rate moves: joints, feet and the path's speed stay the model's; the fit uses
seeds the benchmarks do not.

Course hold: a constant offset fitted over 8 s cannot match a drift that changes with time. `run` drifts left in
its first seconds after a stand and barely later, so its offset turned a minute of `run` 285 deg (median of 6 seeds;
33 without), and the model's own wander curves a minute of `walk` 156 deg. So the stream also steers every held
command back onto its course: the heading it began at, turning at its data's mean rate (``data_heading_rates``,
kept with the offsets), by a proportional correction of the yaw steps (``course_correction``: time constant
``COURSE_TAU_S``, at most ``COURSE_MAX_RATE``), fed back like the offset. A minute of `run` / `walk` then turned 13 /
21 deg (at a 2-s time constant, since shortened), and `turn left` turns at its data's 52 deg/s. A spin much faster
than the cap (a dance) is slowed or sped up by 10 deg/s at most.

The same correction of the sideways step (zero in the data of a text that names no side) was tried and left out:
`bow` then travelled less but leant half as far (median lean 28 -> 14 deg on 18 seeds; its judge passed on 1 seed
instead of 3): in this model a bow's lean and its sideways drift are one mode.

In-place texts: a text whose data travel less than ``IN_PLACE_SPEED`` (bows, waves, raised hands, poses, punches,
`stand`; ``data_in_place``) keeps its place. The stream evens out the planar steps of each of its primitives in the
path it emits, so that the primitive ends where it began, while the model's history keeps the steps it sampled: the
model never answers the correction, and a bow keeps its lean. These texts' drift was a slide: foot skating fell
slightly where it was removed (bow, 18 seeds: median 37.7 -> 35.7 cm/s), and `bow` passed its judge on 7 seeds of
18 instead of 3.
"""

from __future__ import annotations

import logging
import re
from collections import defaultdict
from collections.abc import Iterable

import numpy as np

from textop.errors import TextopError
from textop.motion.features import DPOS, DYAW
from textop.motion.mirror import canonical_side

log = logging.getLogger(__name__)

META_KEY = "heading_bias"
FIT_SEEDS = range(1000, 1012)  # disjoint from the seeds benchmarks and tests sample (0..99)
FIT_SECONDS = 8.0
SIGNIFICANCE = 2.0  # standard errors a text's mean drift must exceed to be corrected
# Course hold: the heading a command began at (plus the data's turning rate) is tracked by feedback with this time
# constant, at most this fast (deg/s), on top of the fitted offsets (which remove the drift of the first seconds).
# 0.75 s (was 2 s): a 5-s walk typed after other commands still curved 28-36 deg at 2 s, so robot and reference
# failed "forward" (bench/robot.py, vocabulary.tsv seeds 0-2: forward 91.7 -> 100 %, sideways 83.3 -> 86.7 %; held-out
# forward 92.6 -> 100 %, turns unchanged at 100 %).
COURSE_TAU_S = 0.75
COURSE_MAX_RATE = 10.0
# m/s of net travel below which a text is done in place: the data's gestures, bows and poses travel < 0.04, its
# kicks, hops and turns on the spot 0.05-0.11, walking 0.19 and faster
IN_PLACE_SPEED = 0.05


class HeadingCalibrationError(TextopError, ValueError):
    """A model the calibration cannot be fitted to."""

    exit_code = 2


def require_calibratable(model) -> None:
    """The offset is a step of the 69-d feature's yaw channel: other representations have none."""
    if model.representation.name != "ours":
        raise HeadingCalibrationError(
            f"heading calibration needs the 69-d 'ours' representation, not {model.representation.name}"
        )


def _canonical_spans(dataset):
    """(canonical text, flipped, the span's frames that step to a next frame) for every labelled span of a
    PrimitiveDataset (clips and their mirror copies)."""
    for feats, labels in zip(dataset.clip_features, dataset.clip_labels, strict=True):
        for s, e, text in labels:
            canon, flip = canonical_side(text)
            yield canon, flip, feats[s : min(e - 1, len(feats))]


def data_heading_rates(dataset) -> dict[str, float]:
    """Mean yaw step per frame (rad, + = left) of every text of a PrimitiveDataset (clips and their mirror copies),
    keyed by canonical text: a left-side text's spans count, mirrored, towards its right-side form."""
    total, frames = defaultdict(float), defaultdict(int)
    for canon, flip, span in _canonical_spans(dataset):
        total[canon] += float(span[:, DYAW.start].sum()) * (-1.0 if flip else 1.0)
        frames[canon] += len(span)
    return {t: total[t] / frames[t] for t in total if frames[t]}


def data_in_place(dataset, fps: float = 50.0) -> list[str]:
    """The canonical texts of a PrimitiveDataset whose spans, together, travel (net, in the heading frame) slower
    than ``IN_PLACE_SPEED``."""
    travel, seconds = defaultdict(float), defaultdict(float)
    for canon, _, span in _canonical_spans(dataset):
        travel[canon] += float(np.linalg.norm(span[:, DPOS.start : DPOS.start + 2].sum(axis=0)))
        seconds[canon] += len(span) / fps
    return sorted(t for t in travel if seconds[t] and travel[t] / seconds[t] < IN_PLACE_SPEED)


def in_place_texts(model) -> frozenset[str]:
    """The canonical texts the model's calibration found done in place (``data_in_place``); empty without one."""
    return frozenset((model.meta.get(META_KEY) or {}).get("in_place", ()))


def course_rates(model) -> dict[str, float]:
    """The data's mean yaw step per frame (rad, canonical texts) the calibration stored (``data_heading_rates``):
    the course a held command follows; empty without a fit."""
    return {t: float(v) for t, v in ((model.meta.get(META_KEY) or {}).get("rates") or {}).items()}


_TURN_WORDS = re.compile(r"\b(turn\w*|spin\w*|rotat\w*|around|circl\w*|twirl\w*|pivot\w*)\b", re.IGNORECASE)


def straight_courses(offsets: dict[str, float], rates: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
    """(offsets, rates) with every text that names no turn held straight: course rate 0 and its data's mean rate
    added to its offset. The data's mean turning of such a text is the mocap subjects' drift, not what was asked
    for: `walk sideways to the right` turns 9.2 deg/s in its data, so a 5-s sidestep turned ~50 deg, and robot and
    reference failed "sideways" (bench/robot.py). Texts that name a turn keep their data's rate."""
    offsets, rates = dict(offsets), dict(rates)
    for text, rate in list(rates.items()):
        if not _TURN_WORDS.search(text):
            offsets[text] = offsets.get(text, 0.0) + rate
            rates[text] = 0.0
    return offsets, rates


def course_correction(yaw_error: float, fps: float = 50.0) -> float:
    """Yaw taken off every frame of the next primitive (rad) when the heading is ``yaw_error`` (rad, + = left) off
    its course: proportional, time constant ``COURSE_TAU_S``, capped at ``COURSE_MAX_RATE``."""
    err = (yaw_error + np.pi) % (2 * np.pi) - np.pi  # face the course, do not unwind laps
    cap = np.radians(COURSE_MAX_RATE) / fps
    return float(np.clip(err / (COURSE_TAU_S * fps), -cap, cap))


def heading_bias(model, cfg_scale: float | None = None) -> dict[str, float]:
    """The model's fitted per-text yaw offsets (rad per frame, canonical texts); empty without a fit, or for
    sampling at a guidance scale other than the one they were fitted at (the drift grows with guidance)."""
    fit = model.meta.get(META_KEY) or {}
    fitted_at = float(fit.get("cfg", model.config.diffusion.cfg_scale))
    if fit.get("texts") and cfg_scale is not None and abs(float(cfg_scale) - fitted_at) > 1e-6:
        log.info("heading calibration fitted at guidance %g, not applied at %g", fitted_at, cfg_scale)
        return {}
    return {t: float(v) for t, v in fit.get("texts", {}).items()}


def fit_heading_bias(model, targets: dict[str, float], texts: Iterable[str] | None = None,
                     seeds: Iterable[int] = FIT_SEEDS, seconds: float = FIT_SECONDS, progress: bool = False,
                     backend: str = "onnx", text_encoder=None) -> dict[str, float]:  # fmt: skip
    """Per canonical text: the yaw offset (rad per frame) that brings the model's mean yaw step over ``seeds`` (1 s
    of "stand", then ``seconds`` of the text) to ``targets[text]`` (0 for a text without data). ~3 s per text on one
    core with the ONNX backend."""
    from tqdm import tqdm

    from textop.generator.stream import StreamingGenerator

    require_calibratable(model)
    seeds = list(seeds)
    canon = {canonical_side(t)[0] for t in (texts if texts is not None else model.meta.get("texts") or [])}
    # "stand" first: every other text is measured after 1 s of it, which should already turn as it will at run time
    canon = sorted(canon, key=lambda t: (t != "stand", t))
    offsets: dict[str, float] = {}
    gen = StreamingGenerator(model, understand=False, hold_after_s=None, backend=backend, threads=1,
                             text_encoder=text_encoder)  # fmt: skip
    gen.heading_bias, gen.course_rates = offsets, {}  # the offsets are fitted on the model's own drift
    stand, steps = round(50.0 / gen.future_len), round(seconds * 50.0 / gen.future_len)

    def error(text: str) -> tuple[float, float]:  # the text's mean yaw step minus the target, and its std. error
        per_seed = []
        for seed in seeds:
            gen.reset(seed=seed)
            for _ in range(stand):
                gen.step("stand")
            per_seed.append(np.mean([gen.step(text).features[:, DYAW.start] for _ in range(steps)]))
        return float(np.mean(per_seed)) - targets.get(text, 0.0), float(np.std(per_seed, ddof=1) / np.sqrt(len(seeds)))

    for text in tqdm(canon, desc="heading calibration", unit="text", disable=not progress):
        offsets[text] = 0.0
        e0, se = error(text)
        if abs(e0) <= SIGNIFICANCE * se:  # not told from seed-to-seed wander: an offset would add drift, not remove it
            continue
        offsets[text] = e0
        e1, _ = error(text)
        slope = float(np.clip((e1 - e0) / e0, -3.0, -0.3))  # d error / d offset
        offsets[text] = e0 - e1 / slope
    return offsets


def add_heading_bias(model, dataset, progress: bool = False, **kwargs) -> dict[str, float]:
    """Fit the model's heading offsets against ``dataset`` (its training data) and keep them in ``model.meta``,
    with the texts it does in place."""
    seeds = list(kwargs.pop("seeds", FIT_SEEDS))  # a list: it is both used and counted
    rates = data_heading_rates(dataset)
    offsets = fit_heading_bias(model, rates, seeds=seeds, progress=progress, **kwargs)
    model.meta[META_KEY] = {"texts": offsets, "cfg": model.config.diffusion.cfg_scale, "seeds": len(seeds),
                            "seconds": kwargs.get("seconds", FIT_SECONDS), "rates": rates,
                            "in_place": data_in_place(dataset)}  # fmt: skip
    return offsets

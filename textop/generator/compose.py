"""Composed texts: a training text that the model does badly on its own can be sampled as a weighted composition of
texts it does well. Guidance then sums the parts' directions, null + s * sum_i w_i (cond_i - null) (composable
diffusion, Liu et al. 2022; ``textop.generator.diffusion.guided``). Everything else keyed by the text stays the
text's own: its heading offset, its course, whether it is done in place, and what the user is shown.

Why: `walk forward and to the left/right` has 4.5 s of data a side. From it the bundled model learnt a walk that
folds forward (lean 61-79 deg) and goes as far sideways as forward. No continuation, calibration or guidance scale
changed that (generator card, sessions 13-17). Its two halves are texts the model does walk upright: `walk` and
`walk sideways to the right`. Composed of them, 4 s of the text lean 7-22 deg, and travel forward and to the side.
The weights were chosen on seeds 100-111, which the benchmarks do not use. A part may be the text itself: of the 29
spans of `sprint` 22 begin from a walk and 2 from a stand, and from a stand the model's sprint barely gets going
(median 1.19 m/s over 4 s); as 0.5 `run` + 0.5 `sprint` it starts like a run and goes on faster than one.

A composition belongs to one model's weights (a retrained model may do the text itself). It is kept in
``model.meta`` and set by ``textop gen compose``, which also refits the text's heading offset for the composed
motion.
"""

from __future__ import annotations

import math

from textop.errors import TextopError
from textop.motion.mirror import canonical_side, mirror_text

META_KEY = "compositions"


class CompositionError(TextopError, ValueError):
    """A composition the model cannot sample."""

    exit_code = 2


def compositions(model) -> dict[str, tuple[tuple[str, float], ...]]:
    """Canonical text -> its parts (canonical-side texts) and their weights, which sum to 1."""
    return {t: tuple((p, float(w)) for p, w in parts) for t, parts in (model.meta.get(META_KEY) or {}).items()}


def parse_part(spec: str) -> tuple[str, float]:
    """'walk=0.75' -> ('walk', 0.75)."""
    text, sep, weight = spec.rpartition("=")
    try:
        value = float(weight)
    except ValueError:
        value = None
    if not sep or not text.strip() or value is None:
        raise CompositionError(f"a part is TEXT=WEIGHT (e.g. 'walk=0.75'), got {spec!r}")
    return text.strip(), value


def set_composition(model, text: str, parts: list[tuple[str, float]] | None) -> str:
    """Sample ``text`` as ``parts`` from now on (None or []: as itself again); returns its canonical form. A
    left-side text is stored as its right-side mirror, with its parts mirrored; the weights are normalised."""
    known = set(model.meta.get("texts") or [])
    canon, flip = canonical_side(text)
    if text not in known:
        raise CompositionError(f"{text!r} is not one of the model's training texts")
    table = dict(model.meta.get(META_KEY) or {})
    if not parts:
        table.pop(canon, None)
    else:
        if len(parts) < 2:
            raise CompositionError("a composition needs at least two parts")
        stored = []
        for part, weight in parts:
            if part not in known:
                raise CompositionError(f"part {part!r} is not one of the model's training texts")
            if not (math.isfinite(weight) and weight > 0):
                raise CompositionError(f"part {part!r} has weight {weight}; weights must be positive")
            part = mirror_text(part) if flip else part
            if canonical_side(part)[1]:
                raise CompositionError(f"part {part!r} names the other side than {canon!r}")
            stored.append([part, float(weight)])
        total = sum(w for _, w in stored)
        table[canon] = [[p, w / total] for p, w in stored]
    model.meta[META_KEY] = table
    return canon

"""Other ways people type the corpus's commonest labels.

The corpus names a walk `walk` and a still moment `stand`; people type "walk forward" or "stand still".
MiniLM does not always land those near the label: "walk forward" is nearer `walk backwards` (cosine 0.82)
and `step forward and back` (0.78) than `walk` (0.76), and a model trained without paraphrases bent over for it. With
``train.paraphrase`` > 0 the generator's training swaps a label for one of these, so they mean the label."""

from __future__ import annotations

PARAPHRASES: dict[str, tuple[str, ...]] = {
    "walk": ("walk forward", "go forward", "move forward", "walk ahead", "walk straight"),
    "stand": ("stand still", "stay still", "stop", "stand there", "idle"),
    "run": ("run forward", "jog forward", "run ahead"),
    "walk backwards": ("walk backward", "go backwards", "move backward", "back up"),
    "jump forward": ("jump", "jump ahead"),
    "raise up both hands": ("raise both hands", "hands up", "raise both arms"),
}


def paraphrases(text: str) -> tuple[str, ...]:
    return PARAPHRASES.get(text, ())

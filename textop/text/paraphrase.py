"""Other ways people type the corpus's commonest labels: a hand-written table plus a small grammar.

The corpus names a walk `walk` and a still moment `stand`; people type "walk forward", "stand still", "lift your
left arm", "please turn to the left". MiniLM places texts by wording, not by what the body should do ("walk
forward" is nearer `walk backwards`, cosine 0.82, than `walk`, 0.76), and a model trained on exact strings
follows the strings. With ``train.paraphrase`` > 0 the generator's training swaps a label for one of its
paraphrases, so they come to mean the label. The grammar composes verbs x body parts x sides x directions x
politeness for each label family, plus one transposition typo of the verb per phrasing; it is written from how
commands are phrased in general, not from the vocabulary benchmark's file (whose overlap is reported there).
``UNSUPPORTED`` lists commands for motions no label covers, which the understanding refuses.
"""

from __future__ import annotations

import itertools
import zlib
from functools import cache

PARAPHRASES: dict[str, tuple[str, ...]] = {
    "walk": ("walk forward", "go forward", "move forward", "walk ahead", "walk straight"),
    "stand": ("stand still", "stay still", "stop", "stand there", "idle"),
    "run": ("run forward", "jog forward", "run ahead"),
    "walk backwards": ("walk backward", "go backwards", "move backward", "back up"),
    "jump forward": ("jump", "jump ahead"),
    "raise up both hands": ("raise both hands", "hands up", "raise both arms"),
}

_POLITE = ("please {}", "{} please", "could you {}", "now {}")
_PACE = ("slowly", "quickly")  # a pace must not outweigh a direction: "walk back slowly" is no `walk slowly`


def _cross(*parts) -> list[str]:
    """Every combination of the word choices, joined with single spaces ('' drops out)."""
    return [" ".join(w for w in combo if w) for combo in itertools.product(*parts)]


def _hand(side: str) -> list[str]:
    own = ("your", "the", "")
    out = _cross(("raise", "lift", "put up", "hold up", "raise up"), own, (side,), ("hand", "arm"))
    out += _cross(("put", "hold", "lift"), ("your", "the"), (side,), ("hand", "arm"), ("up", "up high", "in the air"))
    out += [f"{side} hand up", f"{side} arm up", f"{side} hand in the air"]
    return out


def _wave(side: str) -> list[str]:
    return _cross(("wave",), ("", "with"), ("your", "the", ""), (side,), ("hand", "arm")) + [
        f"wave hello with your {side} hand", f"wave goodbye with your {side} hand", f"wave {side}"]  # fmt: skip


def _turn(side: str) -> list[str]:
    ways = (side, f"to the {side}", f"towards the {side}", f"to your {side}")
    # "go left" on its own: people mean a change of heading ("move/step left" stay sideways).
    return _cross(("turn", "rotate", "spin", "turn around", "face"), ways, ("", *_PACE)) + [f"make a {side} turn",
                                                                                            f"go {side}"]


GRAMMAR: dict[str, list[str]] = {
    "walk": _cross(("walk", "go", "move", "step", "stroll", "march", "head"),
                   ("forward", "forwards", "ahead", "straight ahead", "to the front"), ("", *_PACE))
    + ["start walking", "keep walking", "take a few steps forward", "take some steps forward", "walk a bit",
       "step forward a few times", "take a step forward",
       "go for a walk", "walk normally", "advance", "proceed", "keep going", "move along", "walk fast", "walk quickly",
       "walk briskly", "walk at a normal pace"]
    + _cross(("come", "walk", "step"), ("here", "over here", "to me", "towards me", "closer")) + ["approach"],
    "walk backwards": _cross(("walk", "go", "move", "step"), ("backward", "backwards", "back"), ("", *_PACE))
    + ["back up", "back away", "retreat", "reverse", "take a few steps back", "take some steps backward"],
    "stand": ["stand", "stand still", "stay still", "stay put", "stay where you are", "stop", "stop moving",
              "don't move", "do not move", "do nothing", "wait", "idle", "freeze", "halt", "hold still",
              "be still", "rest", "remain still", "stand there", "stand in place", "stay in place", "stand quietly",
              "just stand", "keep still", "pause", "stand up", "get up", "stand up straight"]
    + _cross(("stop", "quit", "no more"), ("walking", "running", "moving", "turning", "jumping", "waving",
                                           "dancing")) + ["don't walk", "do not walk", "stop that", "enough"],
    "run": _cross(("run", "jog", "dash"), ("", "forward", "ahead", "fast", "quickly"))
    + ["start running", "go fast", "run as fast as you can", "hurry", "hurry up"],
    "sprint": _cross(("sprint",), ("", "forward", "ahead", "fast")) + ["sprint as fast as you can"],
    "walk slowly": ["walk slower", "slow down", "walk at a slow pace", "slow walk", "walk leisurely"],
    "jump forward": _cross(("jump", "hop", "leap"), ("", "up", "forward", "ahead", "once", "in place"))
    + ["do a jump", "make a jump", "make a small jump"],
    "raise up left hand": _hand("left"),
    "raise up right hand": _hand("right"),
    "raise up both hands": _cross(("raise", "lift", "put up", "hold up", "raise up"), ("both", "your", ""),
                                  ("hands", "arms"))
    + ["hands up", "arms up", "both hands up", "both arms up", "put your hands in the air", "hands in the air",
       "raise your arms over your head"],
    "wave left hand": _wave("left"),
    "wave right hand": _wave("right"),
    "wave both hands": _cross(("wave",), ("", "with"), ("both", "your"), ("hands", "arms")),
    "turn left": _turn("left"),
    "turn right": _turn("right"),
    "walk sideways to the left": _cross(("step", "move", "walk", "shuffle", "slide", "side step", "sidestep",
                                         "strafe"), ("left", "to the left", "sideways to the left", "to your left"),
                                        ("", *_PACE)),
    "walk sideways to the right": _cross(("step", "move", "walk", "shuffle", "slide", "side step", "sidestep",
                                          "strafe"), ("right", "to the right", "sideways to the right",
                                                      "to your right"), ("", *_PACE)),
    "walk forward and to the left": _cross(("walk", "go", "head", "move"), ("", *_PACE), ("diagonally", "forward and",
                                           "ahead and"), ("left", "to the left"))
    + ["walk to the front left", "veer left"],
    "walk forward and to the right": _cross(("walk", "go", "head", "move"), ("", *_PACE), ("diagonally", "forward and",
                                            "ahead and"), ("right", "to the right"))
    + ["walk to the front right", "veer right"],
    "bow": ["bow", "take a bow", "bow down", "make a bow", "give a bow", "bow politely", "bow deeply", "bow slowly",
            "bend forward", "bend over", "bend down", "lean forward", "bend at the waist"],
    "hold a horse stance": _cross(("squat", "crouch"), ("", "down", "low")) + _cross(("get", "go", "stay"), ("low",
                                  "down low")) + ["do a squat", "lower your body", "lower yourself", "bend your knees",
                                  "horse stance", "take a horse stance", "stand in a horse stance"],
}  # fmt: skip

# Motions people ask a humanoid for that no label of the corpus covers. A command nearer one of these than to every
# known phrasing is refused (textop.text.understand), not acted on as the nearest known text: a sitting robot is not
# a squatting one. Never trained on.
UNSUPPORTED: tuple[str, ...] = (
    "sit down", "sit", "sit on the floor", "sit on a chair", "kneel", "kneel down", "lie down", "lie on the floor",
    "lie on your back", "crawl", "roll over", "do a push up", "do a sit up", "do a cartwheel", "do a backflip",
    "do a handstand", "do a somersault", "do the splits", "climb the stairs", "swim",
)  # fmt: skip


def _typo(phrase: str) -> str | None:
    """One deterministic transposition of two neighbouring letters of the first word ('walk' -> 'wlak')."""
    word, _, rest = phrase.partition(" ")
    if len(word) < 4:
        return None
    i = 1 + zlib.crc32(phrase.encode()) % (len(word) - 2)
    swapped = word[:i] + word[i + 1] + word[i] + word[i + 2 :]
    return swapped + (" " + rest if rest else "")


@cache
def paraphrases(text: str) -> tuple[str, ...]:
    """Every paraphrase of a label (none for labels outside the table and the grammar), label excluded."""
    base = list(PARAPHRASES.get(text, ())) + GRAMMAR.get(text, [])
    out = list(base)
    for p in base:
        out += [form.format(p) for form in _POLITE[: 1 + zlib.crc32(p.encode()) % 2]]
        typo = _typo(p)
        if typo:
            out.append(typo)
    return tuple(dict.fromkeys(p for p in out if p != text))

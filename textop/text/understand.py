"""What a typed command was understood as: the training text it means, found by cosine similarity in the text
encoder's space among the model's training texts and their known phrasings, and whether that is close enough to
act on. The generator then acts on that training text, so what the user is shown is what the robot does.

Three things MiniLM alone gets wrong, fixed here: it places texts by wording, so "lift your left hand" is nearest
"raise up right hand" (cosine 0.97) — a command that names one side is never matched to a text that names only
the other; a phrasing far from every label in wording may be close to a known paraphrase of one
(``textop.text.paraphrase``), whose label it then gets; and a typo moves a short command anywhere ("rnu", "bwo"),
so a word that is neither in a known phrasing nor an English word is read as the nearest known word, when that
makes the command closer to what the vocabulary knows.

Below ``threshold`` a command is refused ("not understood; closest known: ...") and the robot keeps doing what
it did, instead of acting on a text the model never learnt. So is a command nearer a motion the model has no data
for than to anything it knows (``unsupported``: "sit down", "kneel", "do a cartwheel"): by wording alone "sit down"
is 0.63 from a squatting stance and "lie down" 0.65, above the threshold. The default threshold comes from the
vocabulary benchmark (``bench/generator.py --vocabulary bench/vocabulary.tsv``; its trade-off table is in the
generator's model card).
"""

from __future__ import annotations

import hashlib
import logging
import re
from collections import Counter
from dataclasses import dataclass

import numpy as np

log = logging.getLogger(__name__)

DEFAULT_THRESHOLD = 0.6
_SIDE = re.compile(r"\b(left|right)", re.IGNORECASE)
_WORD = re.compile(r"[a-z]+")
_BOTH = re.compile(r"\b(both|hands|arms)\b", re.IGNORECASE)  # two limbs meant: never a one-sided text


def side_of(text: str) -> str | None:
    """'left' or 'right' when the text names exactly one side; None for neither or both."""
    sides = {w.lower() for w in _SIDE.findall(text)}
    return sides.pop() if len(sides) == 1 else None


@dataclass(frozen=True)
class Understanding:
    text: str  # as typed (normalised)
    known: str  # the training text it was understood as
    similarity: float  # cosine similarity to the closest match (the training text or one of its phrasings)
    understood: bool  # similarity >= the threshold, and no unsupported motion is nearer
    via: str = ""  # the known phrasing that matched, when it was not the training text itself
    unsupported: str = ""  # the motion without data it is nearer (then not understood), e.g. "sit down"

    def describe(self) -> str:
        if self.unsupported:
            return (f"{self.text!r} asks for a motion like {self.unsupported!r}, which the model has no data for "
                    f"(closest known {self.known!r}, similarity {self.similarity:.2f})")  # fmt: skip
        if self.text == self.known:
            return f"{self.text!r} (a trained text)"
        via = f" via {self.via!r}" if self.via and self.via not in (self.text, self.known) else ""
        verb = "understood as" if self.understood else "nearest"
        return f"{self.text!r} {verb} {self.known!r}{via} (similarity {self.similarity:.2f})"


class Vocabulary:
    """The texts a model knows and their phrasings (``aliases``: phrasing -> text), embedded once, and commands for
    motions it has no data for (``unsupported``; any it knows after all are dropped); ``understand(text)`` finds
    what a command means."""

    def __init__(self, encoder, texts, threshold: float = DEFAULT_THRESHOLD, aliases: dict[str, str] | None = None,
                 unsupported=()):  # fmt: skip
        self.texts = list(dict.fromkeys(t for t in texts if t))
        if not self.texts:
            raise ValueError("a vocabulary needs at least one known text")
        known = set(self.texts)
        self.target = {t: t for t in self.texts}
        for phrase, text in (aliases or {}).items():
            if text in known and phrase not in self.target:
                self.target[phrase] = text
        self.phrases = list(self.target)
        self.encoder, self.threshold = encoder, float(threshold)
        self._emb = self._unit(_cached_encode(encoder, self.phrases))
        self.unsupported = [u for u in dict.fromkeys(unsupported) if u not in self.target]
        self._unsupported_emb = self._unit(_cached_encode(encoder, self.unsupported)) if self.unsupported else None
        self._side = np.array([side_of(p) or "" for p in self.phrases])
        self._two_limbed = any(not side_of(p) and _BOTH.search(p) for p in self.phrases)
        self._words = Counter(w for p in self.phrases + self.unsupported for w in _WORD.findall(p.lower()))
        self._lexicon = set(self._words) | set(getattr(encoder, "words", ()))

    @staticmethod
    def _unit(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)

    def _query(self, text: str) -> np.ndarray:
        return self._unit(self.encoder.encode([text]))[0]

    def similarities(self, text: str, query: np.ndarray | None = None) -> np.ndarray:
        """Cosine similarity of ``text`` to every known phrasing (``self.phrases``); phrasings of the other side
        than the one ``text`` names score -1, and so do one-sided phrasings for a text that names both hands or
        arms without a side ("lift your hands up high" is 0.8 from `raise up right hand` by wording). ``query``:
        the text's unit embedding, when it is already at hand."""
        sims = self._emb @ (self._query(text) if query is None else query)
        side = side_of(text)
        if side:
            sims = np.where(self._side == {"left": "right", "right": "left"}[side], -1.0, sims)
        elif self._two_limbed and _BOTH.search(text):
            sims = np.where(self._side != "", -1.0, sims)
        return sims

    def corrected(self, text: str) -> str:
        """``text`` with each unknown word (in no known phrasing, and not an English word where the encoder has a
        lexicon) replaced by the nearest word of the known phrasings: one edit away (a letter wrong, missing,
        extra, or two letters swapped) for words of up to 5 letters, two for longer ones, or split into two known
        words ("standstill" -> "stand still"); words with no such neighbour stay."""

        def fix(m: re.Match) -> str:
            word = m.group(0)
            if len(word) < 3 or word in self._lexicon:
                return word
            limit = 1 if len(word) <= 5 else 2
            # Only words within ``limit`` letters of its length can be within ``limit`` edits: the same answer
            # as searching them all, ~10x sooner (a long typo cost 4 ms of a new command's budget).
            near = min((w for w in self._words if abs(len(w) - len(word)) <= limit),
                       key=lambda w: (edit_distance(word, w, limit), -self._words[w], w), default=None)  # fmt: skip
            if near is not None and edit_distance(word, near) <= limit:
                return near
            splits = (f"{word[:i]} {word[i:]}" for i in range(2, len(word) - 1)
                      if word[:i] in self._words and word[i:] in self._words)  # fmt: skip
            return next(splits, word)

        return _WORD.sub(fix, text.lower())

    def understand(self, text: str, threshold: float | None = None) -> Understanding:
        """What ``text`` means; ``threshold`` (default: the vocabulary's) decides ``understood``. A spelling fix
        (``corrected``) is used when it matches a known phrasing more closely than the text as typed."""
        tau = self.threshold if threshold is None else threshold
        known, sim, via, unsupported = self._match(text)
        fixed = self.corrected(text)
        if fixed != text.lower():
            alt = self._match(fixed)
            if alt[1] > sim:
                known, sim, via, unsupported = alt
        return Understanding(text, known, sim, sim >= tau and not unsupported, "" if via == known else via,
                             unsupported)  # fmt: skip

    def _match(self, text: str) -> tuple[str, float, str, str]:
        """(training text, similarity, the phrasing that matched, the unsupported motion nearer still or ''), the
        text embedded once for both."""
        if text in self.target:
            return self.target[text], 1.0, text, ""
        query = self._query(text)
        sims = self.similarities(text, query)
        i = int(np.argmax(sims))
        sim, nearer = float(sims[i]), ""
        if self._unsupported_emb is not None:
            other = self._unsupported_emb @ query
            j = int(np.argmax(other))
            nearer = self.unsupported[j] if other[j] > sim else ""
        return self.target[self.phrases[i]], sim, self.phrases[i], nearer


def edit_distance(a: str, b: str, bound: int | None = None) -> int:
    """Optimal-string-alignment distance: insertions, deletions, substitutions and swaps of adjacent letters.
    With ``bound``, any distance above it may be returned as ``bound + 1`` (the rows stop once all exceed it)."""
    prev2, prev = None, list(range(len(b) + 1))
    for i in range(1, len(a) + 1):
        cur = [i] + [0] * len(b)
        for j in range(1, len(b) + 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1]))
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                cur[j] = min(cur[j], prev2[j - 2] + 1)
        if bound is not None and min(cur) > bound and min(prev) > bound:  # (a swap reaches back two rows)
            return bound + 1
        prev2, prev = prev, cur
    return prev[-1]


def _cached_encode(encoder, phrases: list[str]) -> np.ndarray:
    """Embeddings of many phrasings, kept in the cache between runs (embedding ~2000 of them takes seconds)."""
    from textop.bundled import cache_dir

    key = hashlib.sha256(("\n".join([getattr(encoder, "name", type(encoder).__name__), *phrases])).encode())
    path = cache_dir() / f"vocabulary-{key.hexdigest()[:16]}.npy"
    if path.is_file():
        emb = np.load(path)
        if emb.shape[0] == len(phrases):
            return emb
    emb = np.asarray(encoder.encode(phrases), dtype=np.float32)
    try:
        from textop.motion.motion import atomic_write

        path.parent.mkdir(parents=True, exist_ok=True)

        def write(tmp):
            with open(tmp, "wb") as f:
                np.save(f, emb)

        atomic_write(path, write)
    except OSError as e:  # a read-only home: embed again next time
        log.debug("vocabulary cache not written: %s", e)
    return emb

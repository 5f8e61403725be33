"""Text commands from people and programs: validation with clear errors, and the current command."""

from __future__ import annotations

import threading
import time
import unicodedata
from dataclasses import dataclass, field

from textop.errors import TextopError

MAX_TEXT_CHARS = 200


class CommandError(TextopError, ValueError):
    """A command we refuse; the message says why. The run continues with the previous text."""


def validate_text(text) -> str:
    """Normalise a command text or raise CommandError (empty, too long, control characters)."""
    if not isinstance(text, str):
        raise CommandError(f"command text must be a string, got {type(text).__name__}")
    text = " ".join(unicodedata.normalize("NFKC", text).split())  # tabs/newlines are just spaces
    if not text:
        raise CommandError("empty command: type what the robot should do, e.g. 'walk forward'")
    if len(text) > MAX_TEXT_CHARS:
        raise CommandError(f"command too long ({len(text)} characters, at most {MAX_TEXT_CHARS})")
    if any(unicodedata.category(c)[0] == "C" for c in text):
        raise CommandError("command contains control characters")
    return text


@dataclass
class Command:
    text: str
    submitted: float  # time.monotonic() when accepted
    seq: int
    source: str = "api"
    understood_as: str | None = None  # the nearest text the generator knows (None: no vocabulary)
    similarity: float | None = None

    def describe(self) -> str:
        if self.understood_as is None or self.understood_as == self.text:
            return self.text
        return f"{self.text} (understood as {self.understood_as!r}, similarity {self.similarity:.2f})"


@dataclass
class CommandBoard:
    """The current command; producers poll ``seq`` to see a change. Thread-safe."""

    text: str = "stand"
    history: list[Command] = field(default_factory=list)

    def __post_init__(self):
        self.listeners: list = []  # called with each accepted Command (logging, recording)
        # text -> textop.text.understand.Understanding; a text it does not understand is refused
        self.interpreter = None
        self.blocked: str | None = None  # why commands are refused now (the robot is stopped), or None
        self._lock = threading.Lock()
        self.seq = 0
        self.history.append(Command(self.text, time.monotonic(), 0, "initial"))

    def submit(self, text, source: str = "api") -> Command:
        clean = validate_text(text)
        if self.blocked:
            raise CommandError(f"refused {clean!r}: {self.blocked}")
        known = sim = None
        if self.interpreter is not None:
            u = self.interpreter(clean)
            if not u.understood:
                like = f"a motion like {u.unsupported!r}, which the model has no data for; " if u.unsupported else ""
                raise CommandError(f"not understood: {clean!r}; {like}closest known: {u.known!r} (similarity "
                                   f"{u.similarity:.2f}); the robot keeps doing what it did")  # fmt: skip
            known, sim = u.known, round(u.similarity, 3)
        with self._lock:
            self.seq += 1
            cmd = Command(clean, time.monotonic(), self.seq, source, known, sim)
            self.text = clean
            self.history.append(cmd)
        for fn in self.listeners:
            fn(cmd)
        return cmd

    def current(self) -> Command:
        with self._lock:
            return self.history[-1]

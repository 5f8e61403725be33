"""One base for the errors textop reports to a person: the CLI prints the message (no traceback, unless -v) and
exits with ``exit_code``. Subclasses keep their builtin base too (ValueError, RuntimeError) for callers."""

from __future__ import annotations


class TextopError(Exception):
    """Bad input or a missing file/asset, explained in the message."""

    exit_code = 1


class UsageError(TextopError):
    """The command line itself is wrong (exit 2, like argparse)."""

    exit_code = 2

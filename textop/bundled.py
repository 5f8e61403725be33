"""Where the models that ship inside the package live (``textop/assets``), in one place."""

from __future__ import annotations

from pathlib import Path

ASSETS = Path(__file__).resolve().parent / "assets"


def bundled_path(*parts: str, hint: str = "") -> Path:
    """Path of a bundled file; FileNotFoundError naming it (and ``hint``) when it is missing."""
    path = ASSETS.joinpath(*parts)
    if not path.is_file():
        raise FileNotFoundError(f"no bundled {'/'.join(parts)} at {path}" + (f"; {hint}" if hint else ""))
    return path

"""The installed ``holosoma-inference`` wheel (Apache-2.0, Amazon FAR), read as files: its G1 ONNX policies.

The package is located without being imported (scripts/setup installs it ``--no-deps``; its declared dependencies
are not there). Both the walking prior (``loco``) and the whole-body tracker (``wbt``) come from it.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from textop.robot import AssetNotFoundError

PACKAGE = "holosoma-inference==0.1.3"
LICENSE = "Apache-2.0 (holosoma-inference 0.1.3, Amazon FAR; https://pypi.org/project/holosoma-inference/)"


def models_dir(sub: str, what: str) -> Path:
    """``holosoma_inference/models/<sub>`` of the installed wheel; ``what`` names the policy in the error."""
    spec = importlib.util.find_spec("holosoma_inference")
    if spec is None or not spec.submodule_search_locations:
        raise AssetNotFoundError(f"{what} ships in the {PACKAGE} wheel, which is not installed; run scripts/setup, "
                                 f"or: pip install --no-deps {PACKAGE}")  # fmt: skip
    return Path(next(iter(spec.submodule_search_locations))) / "models" / sub


def model_file(folder: Path, name: str, files: dict[str, str], kind: str) -> Path:
    """The file of policy ``name`` (one of ``files``) in ``folder``, with a clear error for either miss."""
    if name not in files:
        raise ValueError(f"unknown {kind} {name!r}; choose from {sorted(files)}")
    path = folder / files[name]
    if not path.is_file():
        raise AssetNotFoundError(f"{PACKAGE} is installed but {path} is missing")
    return path


def installed(locate, name: str) -> bool:
    """Whether ``locate(name)`` finds its file."""
    try:
        locate(name)
    except AssetNotFoundError:
        return False
    return True

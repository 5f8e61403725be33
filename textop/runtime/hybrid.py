"""The locomotion-backed controller moved to the deploy layer (textop.control.hybrid); this name stays for the
runtime's callers, benches, tests and notes (``--controller hybrid``)."""

from textop.control.hybrid import *  # noqa: F403
from textop.control.hybrid import (  # noqa: F401
    MEMORY_DIM,
    MEMORY_FIELDS,
    ExportedHybridController,
    ExportedResidualController,
    HybridConfig,
    HybridController,
    arm_command,
    hybrid_step,
    initial_memory,
    split_memory,
    window_velocity,
)

"""The locomotion prior's contract moved to the deploy layer (textop.control.loco); this name stays for the
runtime's callers, benches and notes."""

from textop.control.loco import *  # noqa: F403
from textop.control.loco import LocoPolicy, prior_weights  # noqa: F401

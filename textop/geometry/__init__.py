"""Rotations and frames shared by every layer (numpy and torch)."""

from textop.geometry.rotations import *  # noqa: F401,F403

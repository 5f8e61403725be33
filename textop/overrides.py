"""``KEY=VALUE`` overrides of nested dataclass configs (``--set`` on the training commands)."""

from __future__ import annotations

import ast
import dataclasses


def apply_overrides(cfg, items):
    """``["train.ldm.steps=6000", ...]`` -> set nested fields (values parsed as Python literals)."""
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"expected KEY=VALUE, got {item!r}")
        obj, parts = cfg, key.split(".")
        for p in parts[:-1]:
            obj = getattr(obj, p, None)
            if obj is None or not dataclasses.is_dataclass(obj):
                raise ValueError(f"unknown config key {key!r}")
        if not hasattr(obj, parts[-1]):
            raise ValueError(f"unknown config key {key!r}")
        try:
            v = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            v = value
        if isinstance(v, list) and isinstance(getattr(obj, parts[-1]), tuple):
            v = tuple(v)
        setattr(obj, parts[-1], v)
    return cfg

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
        setattr(obj, parts[-1], _parse(key, value, getattr(obj, parts[-1])))
    return cfg


_BOOLS = {"true": True, "yes": True, "on": True, "1": True, "false": False, "no": False, "off": False, "0": False}


def _parse(key: str, value: str, current):
    """A Python literal, shaped by the field's current value: 'true'/'false' for a bool (a bare string
    'false' would be truthy), tuples stay tuples, and a number field refuses a word."""
    if isinstance(current, bool):
        if value.strip().lower() not in _BOOLS:
            raise ValueError(f"{key} is a bool: expected true or false, got {value!r}")
        return _BOOLS[value.strip().lower()]
    try:
        v = ast.literal_eval(value)
    except (ValueError, SyntaxError):
        v = value
    if isinstance(current, (int, float)) and not isinstance(v, (int, float)):
        raise ValueError(f"{key} is a number: got {value!r}")
    if isinstance(v, list) and isinstance(current, tuple):
        v = tuple(v)
    return v

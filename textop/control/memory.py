"""Controllers' memory: one flat (N, M) array fed back each tick (so a single-file ONNX export can carry it), laid out
as named fields."""

from __future__ import annotations


def split_fields(memory, fields) -> dict:
    """{name: memory[:, columns]} for ``fields`` = ((name, width), ...) in order; numpy or torch."""
    out, a = {}, 0
    for name, width in fields:
        out[name] = memory[:, a : a + width]
        a += width
    return out

"""int8 dynamic quantisation that is accurate on any x86-64 CPU, with its error measured and recorded.

ONNX Runtime's u8 x s8 int8 kernels on CPUs without VNNI (AVX2 only) add pairs of products in int16 and
saturate with full 8-bit weights: the default ``quantize_dynamic`` gave 35 % output error on such a CPU
against ~4 % on a VNNI one. ``reduce_range`` (7-bit weights) cannot saturate, so it is always on;
per-channel scales win back most of the lost resolution (measured on the bundled generator's sampler).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from textop.motion.motion import atomic_write


def relative_error(approx: np.ndarray, exact: np.ndarray) -> float:
    """Mean |approx - exact| over mean |exact|."""
    return float(np.abs(approx - exact).mean() / max(float(np.abs(exact).mean()), 1e-12))


def quantize_int8(fp32_path: str | os.PathLike, path: str | os.PathLike, feeds: dict | None = None) -> float | None:
    """Write the int8 graph of ``fp32_path`` to ``path`` (atomically); with sample ``feeds``, measure the first
    output's relative error against fp32 on them and record it in the metadata as ``int8_relative_error``."""
    import onnx
    import onnxruntime as ort
    from onnxruntime.quantization import QuantType, quantize_dynamic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    root = logging.getLogger()  # the quantiser logs one INFO line per node through the root logger
    level = root.level
    error = None

    def write(tmp):
        nonlocal error
        root.setLevel(logging.ERROR)
        try:
            quantize_dynamic(str(fp32_path), str(tmp), weight_type=QuantType.QInt8, per_channel=True,
                             reduce_range=True)  # fmt: skip
        finally:
            root.setLevel(level)
        model = onnx.load(str(tmp))
        meta = {p.key: p.value for p in model.metadata_props}
        meta["precision"] = "int8"
        meta["int8_scheme"] = "dynamic, per-channel, reduce_range (7-bit weights: no saturation without VNNI)"
        if feeds is not None:
            run = lambda p: ort.InferenceSession(str(p), providers=["CPUExecutionProvider"]).run(None, feeds)[0]  # noqa: E731
            error = relative_error(run(tmp), run(fp32_path))
            meta["int8_relative_error"] = f"{error:.4f}"
        del model.metadata_props[:]
        for k, v in meta.items():
            model.metadata_props.add(key=k, value=v)
        onnx.save(model, str(tmp))

    atomic_write(path, write)
    return error

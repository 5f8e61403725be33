"""ONNX Runtime sessions and metadata, one way for every ONNX file textop runs or writes.

``session`` and ``metadata`` import only onnxruntime (the deploy path); ``export_with_metadata`` imports torch
and onnx when called (training/export side).
"""

from __future__ import annotations

import os
from pathlib import Path


def session(path: str | os.PathLike, threads: int | None = 1, optimize: bool = False):
    """A CPU InferenceSession of ``path`` with ``threads`` intra-op threads (None: onnxruntime's default)."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    if threads:
        opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    if optimize:
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def metadata(sess) -> dict[str, str]:
    """The custom metadata of a session (or of the ONNX file at a path)."""
    if isinstance(sess, (str, os.PathLike)):
        sess = session(sess)
    return dict(sess.get_modelmeta().custom_metadata_map)


def file_format(path: str | os.PathLike) -> str:
    """The ``format`` metadata of an ONNX file ('' when it is not one: its loader says what is wrong)."""
    try:
        return metadata(path).get("format", "")
    except Exception:
        return ""


def stamp_metadata(path: str | os.PathLike, values: dict[str, str], keep: bool = False) -> None:
    """Replace (``keep``: extend) an ONNX file's metadata in place."""
    import onnx

    model = onnx.load(str(path))
    kept = {p.key: p.value for p in model.metadata_props} if keep else {}
    del model.metadata_props[:]
    for key, value in {**kept, **values}.items():
        model.metadata_props.add(key=key, value=value)
    onnx.save(model, str(path))


def export_with_metadata(module, example: tuple, out: str | os.PathLike, input_names, output_names,
                         values: dict[str, str], trace_context=None, dynamic_axes=None) -> Path:  # fmt: skip
    """Trace ``module`` on ``example`` to one ONNX file (opset 17, atomically) carrying ``values`` as metadata;
    ``trace_context``: a context manager active while tracing."""
    import contextlib
    import warnings

    import torch

    from textop.motion.motion import atomic_write

    def write(tmp):
        with warnings.catch_warnings(), trace_context or contextlib.nullcontext():
            warnings.simplefilter("ignore")
            torch.onnx.export(module, example, str(tmp), input_names=list(input_names),
                              output_names=list(output_names), dynamic_axes=dynamic_axes, opset_version=17,
                              dynamo=False)  # fmt: skip
        stamp_metadata(tmp, values)

    return atomic_write(out, write)

"""ONNX export of one whole primitive: K denoiser calls with batched CFG + the VAE decoder, unrolled.

One graph per primitive keeps ONNX Runtime's per-call overhead to one call; the random draws come in
as an input (``noises``) so the torch and ONNX paths give the same output for the same seed.
"""

from __future__ import annotations

import io
import json
import logging
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

from textop.bundled import cache_dir
from textop.generator.model import MotionGenerator
from textop.generator.symmetry import META_KEY, latent_mirror

log = logging.getLogger(__name__)


class SamplerGraph(nn.Module):
    """(history_n (1,H,D), text (P,T), noises (K,1,L,Z), cfg (1,)[, mirror (1,)][, weights (P,)]) -> future_n
    (1,F,D); D = the representation's width (69 for ours), P = ``parts``. The ``mirror`` input (0 or 1, see
    ``sample_future``) is exported on request only: that graph computes both images at every call, twice the work.
    A graph of ``parts`` > 1 samples a composition of that many texts (textop.generator.compose), one more
    denoiser row per part."""

    def __init__(self, model: MotionGenerator, mirror: bool = False, parts: int = 1):
        super().__init__()
        if mirror and latent_mirror(model) is None:
            raise ValueError("a mirror-symmetric sampler needs a model with a latent mirror (textop gen bundle)")
        self.model, self.mirror, self.parts = model, mirror, parts

    def forward(self, history, text, noises, cfg, *extra):
        from textop.generator.sampler import sample_future

        mirror = extra[0] if self.mirror else None
        weights = extra[-1] if self.parts > 1 else None
        return sample_future(self.model, history, text, noises, cfg, mirror, weights)


def _dummy(model: MotionGenerator, mirror: bool = False, parts: int = 1):
    c = model.config
    inputs = [
        torch.zeros(1, c.data.history, model.representation.dim),
        torch.zeros(parts, c.denoiser.text_dim),
        torch.zeros(c.diffusion.steps, 1, c.vae.latent_tokens, c.vae.latent_dim),
        torch.tensor([c.diffusion.cfg_scale]),
    ]
    if mirror:
        inputs.append(torch.ones(1))
    if parts > 1:
        inputs.append(torch.full((parts,), 1.0 / parts))
    return tuple(inputs)


def _drop_weight_aliases(graph) -> None:
    """Rewire consumers of ``Identity(initializer)`` to the initializer itself and drop the Identity.

    The exporter emits such aliases for a module used more than once (the denoiser, unrolled K times),
    and the quantiser only quantises a MatMul whose weight is an initializer: without this, int8
    quantisation reached the first denoiser step only."""
    inits = {i.name for i in graph.initializer}
    alias = {n.output[0]: n.input[0] for n in graph.node if n.op_type == "Identity" and n.input[0] in inits}
    outputs = {o.name for o in graph.output}
    alias = {k: v for k, v in alias.items() if k not in outputs}
    for node in graph.node:
        for i, name in enumerate(node.input):
            if name in alias:
                node.input[i] = alias[name]
    keep = [n for n in graph.node if not (n.op_type == "Identity" and n.output[0] in alias)]
    del graph.node[:]
    graph.node.extend(keep)


def export_sampler(model: MotionGenerator, path: str | os.PathLike, mirror: bool = False, parts: int = 1) -> Path:
    """Write the unrolled sampler as one self-contained .onnx file (atomically); ``mirror``: with the ``mirror``
    input; ``parts`` > 1: a composition of that many texts, with the ``weights`` input."""
    import onnx

    from textop.motion.motion import atomic_write

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sampler = SamplerGraph(model.eval(), mirror, parts).eval()
    names = ["history", "text", "noises", "cfg"] + (["mirror"] if mirror else []) + (["weights"] if parts > 1 else [])

    def write(tmp):
        buf = io.BytesIO()
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            torch.onnx.export(sampler, _dummy(model, mirror, parts), buf, input_names=names,
                              output_names=["future"], opset_version=17, dynamo=False)  # fmt: skip
        proto = onnx.load_from_string(buf.getvalue())
        _drop_weight_aliases(proto.graph)
        onnx.save(proto, str(tmp))

    atomic_write(path, write)
    return path


def sample_feeds(model: MotionGenerator, text: str = "walk", seed: int = 0) -> dict:
    """One realistic sampler input: the standing start, ``text``, fixed noise, the model's guidance."""
    from textop.generator.stream import StreamingGenerator

    gen = StreamingGenerator(model, seed=seed)
    gen.reset(None)
    hist = model.normalize(torch.from_numpy(gen.history)[None]).numpy()
    return {"history": hist.astype(np.float32), "text": gen.text_encoder.encode([text])[:1].astype(np.float32),
            "noises": gen.noises().numpy().astype(np.float32),
            "cfg": np.array([gen.cfg_scale], dtype=np.float32)}  # fmt: skip


def quantize_sampler(model: MotionGenerator, fp32_path: str | os.PathLike, path: str | os.PathLike) -> Path:
    """int8 weights (dynamic quantisation of every weight MatMul; activations quantised per call), its error
    on a standing-start "walk" primitive recorded in the metadata.

    A primitive is memory-bound (the weights are read K+1 times for a handful of tokens), so 4x smaller
    weights are most of the speed-up."""
    from textop.onnx_int8 import quantize_int8

    error = quantize_int8(fp32_path, path, feeds=sample_feeds(model))
    log.info("int8 sampler: %.1f %% mean relative error against fp32 on a standing-start 'walk' primitive",
             100 * error)  # fmt: skip
    return Path(path)


def cached_sampler(model: MotionGenerator, mirror: bool = False, parts: int = 1) -> Path:
    """The model's fp32 sampler graph, exported on first use and reused after (keyed by the weights, the config,
    the latent mirror if the graph has one, the number of composed texts and the torch/exporter versions); a
    temporary export where the cache cannot be written."""
    import hashlib

    h = hashlib.sha256()
    h.update(json.dumps(model.config.to_dict(), sort_keys=True).encode())
    h.update(torch.__version__.encode())
    if mirror:
        h.update(json.dumps(model.meta.get(META_KEY)).encode())
    for k, v in model.state_dict().items():
        h.update(k.encode())
        h.update(v.detach().cpu().numpy().tobytes())
    suffix = f"-x{parts}" if parts > 1 else ""
    path = cache_dir() / f"sampler-{h.hexdigest()[:16]}{suffix}.onnx"
    if path.is_file():
        return path
    try:
        return export_sampler(model, path, mirror, parts)
    except OSError as e:  # read-only home: a per-process export
        log.info("sampler cache %s not writable (%s); exporting to a temporary file", path.parent, e)
        tmp = Path(tempfile.mkdtemp(prefix="textop_onnx_"))
        return export_sampler(model, tmp / "sampler.onnx", mirror, parts)


class OnnxSampler:
    """ONNX Runtime session of the sampler (with no path: the model's cached export, made on first use, with the
    ``mirror`` input if asked for). A composition of texts (``weights``) runs the model's cached composed graph,
    opened on first use."""

    def __init__(self, model: MotionGenerator, path=None, threads: int | None = None, mirror: bool = False):
        if path is None:
            path = cached_sampler(model, mirror)
        self.model, self.threads, self.path = model, threads or 1, Path(path)
        self.session = self._open(path)
        self.mirror = "mirror" in {i.name for i in self.session.get_inputs()}
        self._composed: dict[int, object] = {}

    def _open(self, path):
        from textop.onnx_io import session

        return session(path, self.threads, optimize=True)

    def run(self, history_n: np.ndarray, text: np.ndarray, noises: np.ndarray, cfg: float,
            mirror: float = 0.0, weights: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        feeds = {"history": history_n.astype(np.float32), "text": text.astype(np.float32),
                 "noises": noises.astype(np.float32), "cfg": np.array([cfg], dtype=np.float32)}  # fmt: skip
        if self.mirror:
            feeds["mirror"] = np.array([mirror], dtype=np.float32)
        elif mirror:
            raise ValueError(f"{self.path} was exported without the mirror input (export_sampler(..., mirror=True))")
        sess = self.session
        if weights is not None:
            sess, feeds["weights"] = self.composed(len(weights)), np.asarray(weights, dtype=np.float32)
        return sess.run(None, feeds)[0]

    def composed(self, parts: int):
        """The session that samples a composition of ``parts`` texts (exported and opened on first use)."""
        if parts not in self._composed:
            self._composed[parts] = self._open(cached_sampler(self.model, self.mirror, parts))
        return self._composed[parts]

"""Composed texts: what a composition may hold, how the stream and the CLI use it (the guidance formula:
test_diffusion.py)."""

import numpy as np
import pytest
import torch
from helpers import StableHashEncoder

from textop.cli.main import main
from textop.generator.compose import CompositionError, compositions, parse_part, set_composition
from textop.generator.config import cpu_config
from textop.generator.model import MotionGenerator
from textop.generator.stream import StreamingGenerator

TEXTS = ["walk", "stand", "walk sideways to the left", "walk sideways to the right", "walk forward and to the left",
         "walk forward and to the right"]  # fmt: skip


@pytest.fixture()
def model():
    torch.manual_seed(0)
    cfg = cpu_config()
    cfg.data.canonical_side = True
    m = MotionGenerator(cfg).eval()
    m.meta["texts"] = list(TEXTS)
    return m


def test_a_composition_names_known_texts_on_its_own_side(model):
    with pytest.raises(CompositionError, match="not one of the model's training texts"):
        set_composition(model, "jump", [("walk", 0.5), ("stand", 0.5)])
    with pytest.raises(CompositionError, match="part 'run'"):
        set_composition(model, "walk", [("walk", 0.5), ("run", 0.5)])
    with pytest.raises(CompositionError, match="weights must be positive"):
        set_composition(model, "walk", [("walk", 1.0), ("stand", 0.0)])
    with pytest.raises(CompositionError, match="weights must be positive"):
        set_composition(model, "walk", [("walk", 1.0), ("stand", float("nan"))])
    with pytest.raises(CompositionError, match="at least two"):
        set_composition(model, "walk", [("stand", 1.0)])
    with pytest.raises(CompositionError, match="other side"):
        set_composition(model, "walk forward and to the right", [("walk", 0.5), ("walk sideways to the left", 0.5)])
    assert compositions(model) == {}
    # a left-side text is kept as its right-side mirror, parts mirrored too; weights are normalised
    canon = set_composition(model, "walk forward and to the left", [("walk", 3.0), ("walk sideways to the left", 1.0)])
    assert canon == "walk forward and to the right"
    assert compositions(model) == {canon: (("walk", 0.75), ("walk sideways to the right", 0.25))}
    set_composition(model, "walk forward and to the right", None)
    assert compositions(model) == {}


@pytest.mark.parametrize("spec", ["walk", "walk=", "=0.5", "walk=much"])
def test_a_bad_part_is_refused_by_name(spec):
    with pytest.raises(CompositionError, match="TEXT=WEIGHT"):
        parse_part(spec)
    assert parse_part("walk sideways to the right=0.25") == ("walk sideways to the right", 0.25)


def _walk(model, text, backend="torch", seed=3):
    gen = StreamingGenerator(model, seed=seed, text_encoder=StableHashEncoder(), backend=backend, understand=False)
    return np.concatenate([gen.step(text).features for _ in range(3)])


def test_the_stream_samples_a_composed_text_from_its_parts(model, tmp_path, monkeypatch):
    monkeypatch.setenv("TEXTOP_CACHE", str(tmp_path / "cache"))
    alone = _walk(model, "walk forward and to the left")
    set_composition(model, "walk forward and to the right", [("walk", 0.5), ("walk", 0.5)])
    # two equal halves of `walk` are `walk`: the composed text moves exactly as `walk` does
    np.testing.assert_allclose(_walk(model, "walk forward and to the right"), _walk(model, "walk"), atol=1e-5)
    set_composition(model, "walk forward and to the left", [("walk", 0.75), ("walk sideways to the left", 0.25)])
    composed = _walk(model, "walk forward and to the left")
    assert not np.allclose(composed, alone, atol=1e-3) and not np.allclose(composed, _walk(model, "walk"), atol=1e-3)
    np.testing.assert_allclose(_walk(model, "walk forward and to the left", "onnx"), composed, atol=1e-4)


def test_compose_command_keeps_the_composition_and_refits_the_offset(model, tmp_path):
    from textop.generator.heading import META_KEY, heading_bias

    model.meta[META_KEY] = {"texts": {t: 0.0 for t in TEXTS}, "cfg": 5.0, "rates": {}, "in_place": []}
    model.save(tmp_path / "m.pt")
    args = ["gen", "compose", "--model", str(tmp_path / "m.pt"), "--out", str(tmp_path / "c.pt"),
            "--text", "walk forward and to the right"]  # fmt: skip
    assert main(args + ["--part", "walk=0.75", "--part", "walk sideways to the right=0.25"]) == 0
    composed = MotionGenerator.load(tmp_path / "c.pt")
    assert compositions(composed) == {
        "walk forward and to the right": (("walk", 0.75), ("walk sideways to the right", 0.25))
    }
    assert set(heading_bias(composed)) == set(TEXTS)  # the text's offset is refitted, the others kept
    assert compositions(MotionGenerator.load(tmp_path / "m.pt")) == {}  # --out leaves the input as it was
    assert main(args + ["--part", "walk=0.75", "--part", "run=0.25"]) == 2  # not a training text
    assert main(args) == 2  # neither parts nor --clear
    assert main(["gen", "compose", "--model", str(tmp_path / "c.pt"), "--text", "walk forward and to the left",
                 "--clear"]) == 0  # fmt: skip
    assert compositions(MotionGenerator.load(tmp_path / "c.pt")) == {}

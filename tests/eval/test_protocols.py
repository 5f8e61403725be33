"""Generation protocols end to end with an untrained cpu-preset generator and the bundled evaluator."""

import numpy as np
import pytest
import torch
from helpers import synthetic_motion

from textop.eval.protocols import evaluate_generation, segments, transitions


def _labelled(seed):
    m = synthetic_motion(260, seed=seed)
    m.labels = [(0, 130, "walk"), (130, 260, "wave left hand")]
    return m


def test_segments_and_transitions_layout():
    segs = segments([_labelled(0)], max_frames=100, min_frames=30)
    assert [s.motion.num_frames for s in segs] == [101, 101]  # the 30-frame rests are too short
    tr = transitions([_labelled(0)])
    assert len(tr) == 1 and tr[0].text_a == "walk" and tr[0].text_b == "wave left hand"
    assert tr[0].real_window.num_frames == 30 and tr[0].first.num_frames == 130


def test_generation_protocol_runs_and_reports_every_metric():
    from textop.eval.evaluator import Evaluator, bundled_evaluator_path
    from textop.generator.config import get_preset
    from textop.generator.model import MotionGenerator
    from textop.generator.stream import StreamingGenerator

    if not bundled_evaluator_path().exists():
        pytest.skip("no bundled evaluator")
    torch.manual_seed(0)
    torch.set_num_threads(1)
    gen = StreamingGenerator(MotionGenerator(get_preset("cpu")))
    ev = Evaluator.load()
    res = evaluate_generation(gen, ev, [_labelled(s) for s in range(4)], replications=2, progress=False)
    assert res.counts == {"segments": 8, "transitions": 4}
    from textop.eval.protocols import FOOT_KEYS

    assert set(res.segment) == {"FID", "Diversity", "MM-Dist", *FOOT_KEYS}  # < 32 pairs: no R-precision
    assert set(res.transition) == {"FID", "Diversity", "PJ", "AUJ"}
    for table in (res.segment, res.transition, res.dataset_segment, res.dataset_transition):
        for key, (mean, ci) in table.items():
            if not key.startswith("swing"):  # no clearance figure where no foot swings
                assert np.isfinite(mean) and np.isfinite(ci), key
    assert res.jerk_curves["generated"].shape == (27,)

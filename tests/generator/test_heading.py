"""Heading calibration: the data's heading rates, the fitted offsets, where the stream applies them."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch
from helpers import StableHashEncoder

from textop.generator.config import cpu_config
from textop.generator.heading import META_KEY, data_heading_rates, data_in_place, fit_heading_bias, heading_bias
from textop.generator.model import MotionGenerator
from textop.generator.stream import StreamingGenerator
from textop.geometry import quat_yaw
from textop.motion.features import DPOS, DYAW


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    cfg = cpu_config()
    cfg.data.canonical_side = True  # as the bundled model: a left-side text is sampled as its right-side mirror
    return MotionGenerator(cfg).eval()


def _clip(frames, dyaw):
    f = np.zeros((frames, 69), dtype=np.float32)
    f[:, DYAW] = dyaw
    return f


def test_data_rates_are_per_canonical_text_with_left_spans_mirrored():
    ds = SimpleNamespace(
        clip_features=[_clip(101, 0.02), _clip(101, -0.02), _clip(51, 0.01), _clip(51, -0.01)],
        clip_labels=[[(0, 101, "walk sideways to the left")], [(0, 101, "walk sideways to the right")],
                     [(0, 51, "walk")], [(0, 51, "walk")]],
    )  # fmt: skip
    rates = data_heading_rates(ds)
    assert set(rates) == {"walk sideways to the right", "walk"}  # the left text counts towards its right form
    assert rates["walk sideways to the right"] == pytest.approx(-0.02)
    assert rates["walk"] == pytest.approx(0.0, abs=1e-9)  # a clip and its mirror image turn both ways alike


def test_in_place_texts_are_those_whose_data_barely_travel():
    steps = np.zeros((4, 101, 69), dtype=np.float32)
    steps[0, :, DPOS.start] = 0.02  # 1 m/s forward
    steps[1, :50, DPOS.start], steps[1, 50:, DPOS.start] = 0.02, -0.02  # there and back: no net travel
    steps[2, :, DPOS.start + 1] = 0.0005  # 0.025 m/s sideways drift
    steps[3, :, DPOS.start + 1] = -0.002  # 0.1 m/s: a slow shuffle is still travel
    ds = SimpleNamespace(clip_features=list(steps),
                         clip_labels=[[(0, 101, "walk")], [(0, 101, "step forward and back")],
                                      [(0, 101, "wave left hand")], [(0, 101, "shuffle")]])  # fmt: skip
    assert data_in_place(ds) == ["step forward and back", "wave right hand"]  # canonical texts


def test_an_in_place_text_keeps_its_place_while_the_model_keeps_its_steps(model):
    """The emitted path of an in-place text has no net travel per primitive and a held heading; the features (the
    model's history)
    are what it sampled, so the next primitive is the same with or without."""

    def run(calibrated, text="bow"):
        gen = StreamingGenerator(model, seed=3, text_encoder=StableHashEncoder(), understand=False,
                                 heading_calibration=calibrated)  # fmt: skip
        gen.reset()
        return [gen.step(text) for _ in range(3)]

    model.meta[META_KEY] = {"texts": {}, "in_place": ["bow"]}
    try:
        pinned, free = run(True), run(False)
        for p, f in zip(pinned, free, strict=True):
            np.testing.assert_allclose(p.features, f.features, atol=1e-6)
        start = [p.motion.root_pos[0, :2] for p in pinned]
        np.testing.assert_allclose(start, [start[0]] * 3, atol=1e-9)  # each primitive starts where the last did
        assert np.linalg.norm(free[-1].motion.root_pos[0, :2] - free[0].motion.root_pos[0, :2]) > 0.01
        yaw = lambda prims: np.unwrap(np.concatenate([quat_yaw(p.motion.root_quat) for p in prims]))  # noqa: E731
        np.testing.assert_allclose(yaw(pinned), yaw(pinned)[0], atol=1e-9)  # its heading is held too
        assert np.ptp(yaw(free)) > 1e-3
        walk_on, walk_off = run(True, "walk"), run(False, "walk")
        np.testing.assert_allclose(walk_on[-1].motion.root_pos, walk_off[-1].motion.root_pos, atol=1e-6)
    finally:
        model.meta.pop(META_KEY)


def _first_steps(model, text, **kw):  # of the first primitive (later ones continue a different history)
    gen = StreamingGenerator(model, seed=3, text_encoder=StableHashEncoder(), understand=False, **kw)
    gen.reset()
    return gen.step(text).features[:, DYAW.start]


def test_the_stream_takes_each_texts_offsets_off_what_it_samples(model):
    model.meta[META_KEY] = {"texts": {"wave right hand": 0.01}}
    try:
        raw = _first_steps(model, "wave right hand", heading_calibration=False)
        np.testing.assert_allclose(_first_steps(model, "wave right hand"), raw - 0.01, atol=1e-6)
        # a left-side text is its right-side form mirrored: the offset applies there, so its sign flips here
        left = _first_steps(model, "wave left hand", heading_calibration=False)
        np.testing.assert_allclose(_first_steps(model, "wave left hand"), left + 0.01, atol=1e-6)
        np.testing.assert_allclose(_first_steps(model, "walk"), _first_steps(model, "walk", heading_calibration=False))
        # fitted at the model's guidance (5): at another the drift differs, so nothing is taken off
        at3 = _first_steps(model, "wave right hand", cfg_scale=3.0)
        np.testing.assert_allclose(at3, _first_steps(model, "wave right hand", cfg_scale=3, heading_calibration=False))
    finally:
        model.meta.pop(META_KEY)


def _mean_yaw_step(model, text, offsets, seeds):
    """Mean yaw step of the primitives of 4 s of ``text`` after 1 s of stand."""
    out = []
    for seed in seeds:
        gen = StreamingGenerator(
            model, seed=seed, text_encoder=StableHashEncoder(), understand=False, hold_after_s=None
        )
        gen.heading_bias = offsets
        gen.reset()
        for _ in range(6):
            gen.step("stand")
        out += [gen.step(text).features[:, DYAW.start] for _ in range(25)]
    return float(np.concatenate(out).mean())


def _per_seed(model, text, seeds):
    return [_mean_yaw_step(model, text, {}, [s]) for s in seeds]


def _std_error(per_seed):
    return float(np.std(per_seed, ddof=1) / np.sqrt(len(per_seed)))


def test_fitted_offsets_bring_the_heading_rate_to_the_data(model, tmp_path):
    seeds = [0, 1, 2]
    targets = {}
    for text, side in (("walk", 1), ("turn right", -1)):  # the data turn 6 standard errors away from the model
        per_seed = _per_seed(model, text, seeds)
        targets[text] = float(np.mean(per_seed)) + side * 6 * _std_error(per_seed)
    offsets = fit_heading_bias(model, targets, texts=["walk", "turn left"], seeds=seeds, seconds=4.0,
                               backend="torch", text_encoder=StableHashEncoder())  # fmt: skip
    assert set(offsets) == {"walk", "turn right"}  # canonical texts only
    for text, target in targets.items():
        before = abs(_mean_yaw_step(model, text, {}, seeds) - target)
        after = abs(_mean_yaw_step(model, text, offsets, seeds) - target)
        assert after < 0.25 * before, (text, before, after)
    model.meta[META_KEY] = {"texts": offsets}
    try:
        model.save(tmp_path / "m.pt")
        assert heading_bias(MotionGenerator.load(tmp_path / "m.pt")) == pytest.approx(offsets)
    finally:
        model.meta.pop(META_KEY)


def test_a_drift_within_the_seeds_wander_gets_no_offset(model):
    seeds = [0, 1, 2]
    per_seed = _per_seed(model, "walk", seeds)
    for off, corrected in ((0.5, False), (4.0, True)):  # the data's mean this many standard errors away
        targets = {"walk": float(np.mean(per_seed)) - off * _std_error(per_seed)}
        offsets = fit_heading_bias(model, targets, texts=["walk"], seeds=seeds, seconds=4.0, backend="torch",
                                   text_encoder=StableHashEncoder())  # fmt: skip
        assert (offsets["walk"] != 0.0) == corrected, off


def test_a_model_of_another_representation_is_refused():
    from textop.generator.heading import HeadingCalibrationError

    cfg = cpu_config()
    cfg.data.representation = "humanml3d"
    with pytest.raises(HeadingCalibrationError, match="'ours' representation, not humanml3d"):
        fit_heading_bias(MotionGenerator(cfg), {})


def test_the_course_correction_is_proportional_capped_and_faces_the_course():
    from textop.generator.heading import COURSE_MAX_RATE, COURSE_TAU_S, course_correction

    cap = np.radians(COURSE_MAX_RATE) / 50
    assert course_correction(0.0) == 0.0
    assert course_correction(0.1) == pytest.approx(0.1 / (COURSE_TAU_S * 50))  # 0.1 rad left: turn back right
    assert course_correction(-0.1) == pytest.approx(-0.1 / (COURSE_TAU_S * 50))
    assert course_correction(2.0) == pytest.approx(cap) and course_correction(-2.0) == pytest.approx(-cap)
    assert course_correction(2 * np.pi - 0.1) == pytest.approx(-0.1 / (COURSE_TAU_S * 50))  # a lap is no error


def _second_primitive(model, text, heading, **kw):
    """The second primitive's yaw steps of ``text`` after its heading was set to ``heading(start, now)`` (rad; the
    heading the command began at and the one the first primitive ended at)."""
    gen = StreamingGenerator(model, seed=3, text_encoder=StableHashEncoder(), understand=False, **kw)
    gen.reset()
    start = gen.next_yaw
    gen.step(text)
    gen.next_yaw = heading(start, gen.next_yaw)
    return gen, gen.step(text).features[:, DYAW.start]


def test_a_held_command_is_steered_back_onto_its_course(model):
    from textop.generator.heading import COURSE_MAX_RATE

    model.meta[META_KEY] = {"texts": {}, "rates": {"walk": 0.0, "turn right": -0.01}}
    try:
        cap = np.radians(COURSE_MAX_RATE) / 50
        nudged = lambda start, now: now + 0.5  # noqa: E731
        _, free = _second_primitive(model, "walk", nudged, heading_calibration=False)
        _, held = _second_primitive(model, "walk", nudged)
        np.testing.assert_allclose(held[-3:], free[-3:] - cap, atol=1e-6)  # turned back right at the cap
        # a left-side text follows its data's mirrored rate (+0.01 a frame): exactly on course, nothing is taken off
        on_course = lambda start, now: start + 0.01 * 8  # noqa: E731
        gen, held = _second_primitive(model, "turn left", on_course)
        _, free = _second_primitive(model, "turn left", on_course, heading_calibration=False)
        np.testing.assert_allclose(held[-3:], free[-3:], atol=1e-6)
        # another command starts a new course from where the robot is
        gen.step("turn right")
        assert gen._course == ("turn right", False) and gen._course_frames == 8
    finally:
        model.meta.pop(META_KEY)


def test_texts_that_name_no_turn_are_held_straight_and_turns_keep_their_rate():
    from textop.generator.heading import straight_courses

    offsets, rates = straight_courses({"walk sideways to the right": 0.01, "turn right": 0.02},
                                      {"walk sideways to the right": 0.003, "turn right": -0.018,
                                       "walk and turn right": -0.008, "dance": 0.001})  # fmt: skip
    assert rates == {"walk sideways to the right": 0.0, "turn right": -0.018, "walk and turn right": -0.008,
                     "dance": 0.0}  # fmt: skip
    assert offsets == pytest.approx({"walk sideways to the right": 0.013, "turn right": 0.02, "dance": 0.001})

import numpy as np
import pytest
import torch

from textop.generator.config import cpu_config
from textop.generator.model import MotionGenerator
from textop.generator.schedule import TextScheduleError, generate_schedule, parse_schedule
from textop.generator.stream import StreamingGenerator
from textop.motion.mirror import mirror_text
from textop.motion.motion import MotionError
from textop.robot import joint_limits
from textop.text.base import TextEncoder


class HashEncoder(TextEncoder):
    """Deterministic stand-in with the model's text width (keeps these tests free of MiniLM)."""

    name, dim = "hash", 384

    def _embed(self, texts):
        return np.stack([np.random.default_rng(abs(hash(t)) % 2**32).standard_normal(384) for t in texts])


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return MotionGenerator(cpu_config()).eval()


def _gen(model, **kw):
    return StreamingGenerator(model, text_encoder=HashEncoder(), **kw)


def _valid(m):
    lim = joint_limits()
    assert np.isfinite(m.root_pos).all() and np.isfinite(m.dof_pos).all()
    np.testing.assert_allclose(np.linalg.norm(m.root_quat, axis=1), 1.0, atol=1e-6)
    assert (m.dof_pos >= lim[:, 0] - 1e-9).all() and (m.dof_pos <= lim[:, 1] + 1e-9).all()
    assert set(np.unique(m.contacts)) <= {0.0, 1.0}


def test_step_shapes_and_validity(model):
    g = _gen(model, seed=3)
    for text in ("walk", "", "wave left hand", "walk"):  # switching text at every step
        p = g.step(text)
        assert p.features.shape == (8, 69) and p.motion.num_frames == 8
        _valid(p.motion)
    assert g.frame == 32 and g.history.shape == (2, 69)


def test_seeded_and_global_pose_continuity(model, walking_clip):
    from textop.geometry import quat_to_euler, rotate_z

    a, b, c = _gen(model, seed=1), _gen(model, seed=1), _gen(model, seed=2)
    pa = [a.step("walk") for _ in range(2)]
    pb = b.step("walk")
    np.testing.assert_array_equal(pa[0].motion.dof_pos, pb.motion.dof_pos)
    assert not np.allclose(pa[0].motion.dof_pos, c.step("walk").motion.dof_pos)
    # the second primitive starts where the first one's last frame moves to (global integration)
    m0, f0 = pa[0].motion, pa[0].features
    yaw = quat_to_euler(m0.root_quat[-1])[2]
    expect = m0.root_pos[-1] + rotate_z(np.asarray(yaw), f0[-1, 7:10])
    np.testing.assert_allclose(pa[1].motion.root_pos[0, :2], expect[:2], atol=1e-6)
    expect_yaw = yaw + f0[-1, 4]
    got_yaw = quat_to_euler(pa[1].motion.root_quat[0])[2]
    assert np.cos(got_yaw - expect_yaw) == pytest.approx(1.0, abs=1e-9)
    # reset from a real motion: the stream continues from its last frame
    init = walking_clip.slice(100, 110)
    a.reset(init)
    first = a.step("walk").motion
    np.testing.assert_allclose(first.root_pos[0, :2], init.root_pos[-1, :2], atol=1e-9)
    with pytest.raises(MotionError, match="frames"):
        a.reset(walking_clip.slice(0, 2))


def test_onnx_matches_torch(model, tmp_path):
    from textop.generator.export import export_sampler

    path = export_sampler(model, tmp_path / "s.onnx")
    t, o = _gen(model, seed=5), _gen(model, seed=5, backend="onnx", onnx_path=path)
    for text in ("walk", "run", ""):
        ft, fo = t.step(text).features, o.step(text).features
        np.testing.assert_allclose(fo, ft, atol=1e-4, rtol=0)


def test_int8_sampler_quantises_every_denoiser_step(model, tmp_path):
    """The unrolled graph reuses the denoiser's weights K times; all K uses must be quantised."""
    import onnx

    from textop.generator.export import export_sampler, quantize_sampler

    fp32 = export_sampler(model, tmp_path / "s.onnx")
    int8 = quantize_sampler(model, fp32, tmp_path / "s8.onnx")
    graph = onnx.load(str(int8)).graph
    inits = {i.name for i in graph.initializer}
    float_weight_matmuls = [n.name for n in graph.node if n.op_type in ("MatMul", "Gemm") and n.input[1] in inits]
    assert float_weight_matmuls == []
    assert not any(n.op_type == "Identity" and n.input[0] in inits for n in onnx.load(str(fp32)).graph.node)
    t, o = _gen(model, seed=5), _gen(model, seed=5, backend="onnx", onnx_path=int8)
    ft, fo = t.step("walk").features, o.step("walk").features
    assert np.abs(fo - ft).mean() < 0.1 * np.abs(ft).mean()
    meta = {p.key: p.value for p in onnx.load(str(int8)).metadata_props}
    assert meta["precision"] == "int8" and float(meta["int8_relative_error"]) < 0.1


def test_schedule_parsing_and_generation(model):
    assert parse_schedule("stand:2, walk forward:4,wave left hand:0.5") == [
        ("stand", 2.0), ("walk forward", 4.0), ("wave left hand", 0.5)]  # fmt: skip
    for bad in ("walk", "walk:0", "walk:-1", "walk:x", ":3", " , "):
        with pytest.raises(TextScheduleError):
            parse_schedule(bad)
    m, ms = generate_schedule(_gen(model), parse_schedule("stand:0.32, walk:0.64"))
    assert m.num_frames == 48 and m.labels == [(0, 16, "stand"), (16, 48, "walk")] and ms > 0
    _valid(m)


def test_reset_uses_the_default_pose_or_the_models_rest_pose(model, labelled_clips):
    from textop.data.primitives import PrimitiveDataset
    from textop.generator.stream import default_pose_motion, rest_history
    from textop.motion.features import motion_to_features

    rest = rest_history(PrimitiveDataset(labelled_clips))
    assert rest is not None and np.asarray(rest).shape == (2, 69)
    model.meta["rest_history"] = rest
    try:
        default = _gen(model).history
        np.testing.assert_allclose(default, motion_to_features(default_pose_motion(3))[0][-2:], atol=1e-6)
        g = _gen(model, start="rest")
        np.testing.assert_allclose(g.history, np.asarray(rest, np.float32))
        assert g.next_pos[2] == pytest.approx(rest[-1][10], abs=1e-6)  # height of the rest frame
        first = g.step("stand").motion
        np.testing.assert_allclose(first.root_pos[0, :2], 0.0)  # starts at the origin
        _valid(first)
    finally:
        del model.meta["rest_history"]


def test_canonical_side_streams_are_exact_mirror_images(walking_clip):
    """With data.canonical_side a left-side text is the mirror image of its right-side text from the
    mirrored state: same seed, mirrored start -> mirrored features, and the left text never reaches the model."""
    from textop.motion.features import mirror_features
    from textop.motion.mirror import mirror_motion

    cfg = cpu_config()
    cfg.data.canonical_side = True
    torch.manual_seed(0)
    model = MotionGenerator(cfg).eval()
    seen = []

    class Recording(HashEncoder):
        def _embed(self, texts):
            seen.extend(texts)
            return super()._embed(texts)

    start = walking_clip.slice(500, 510)
    a, b = StreamingGenerator(model, seed=4, text_encoder=Recording()), _gen(model, seed=4)
    a.reset(start)
    b.reset(mirror_motion(start))
    for text in ("turn left", "wave left hand"):
        pa, pb = a.step(text), b.step(mirror_text(text))
        np.testing.assert_allclose(pa.features, mirror_features(pb.features), atol=1e-5)
        assert pa.motion.labels == [(0, 8, text)]
    assert seen == ["turn right", "wave right hand"]


def test_blend_seam_joins_the_history_and_keeps_dq_consistent():
    from textop.generator.stream import blend_seam
    from textop.motion.features import DDOF, DOF

    rng = np.random.default_rng(0)
    hist, fut = rng.normal(size=(2, 69)), rng.normal(size=(8, 69))
    out = blend_seam(hist, fut, 4)
    np.testing.assert_allclose(out[0, DOF], hist[-1, DOF] + hist[-1, DDOF])  # continues the history
    np.testing.assert_array_equal(out[4:], fut[4:])  # untouched after the fade: the next history is the model's
    np.testing.assert_array_equal(np.delete(out, np.r_[DOF, DDOF], axis=1), np.delete(fut, np.r_[DOF, DDOF], axis=1))
    # dq stays the frame-to-frame change wherever the shift acts
    np.testing.assert_allclose(out[1:5, DOF] - out[:4, DOF] - (fut[1:5, DOF] - fut[:4, DOF]),
                               out[:4, DDOF] - fut[:4, DDOF], atol=1e-12)  # fmt: skip
    np.testing.assert_array_equal(blend_seam(hist, fut, 0), fut)


def test_the_onnx_sampler_is_exported_once_and_cached(model, tmp_path, monkeypatch):
    from textop.generator import export

    monkeypatch.setenv("TEXTOP_CACHE", str(tmp_path / "cache"))
    first = export.cached_sampler(model)
    mtime = first.stat().st_mtime_ns
    assert export.cached_sampler(model) == first and first.stat().st_mtime_ns == mtime  # reused, not re-exported
    other = MotionGenerator(model.config)  # other weights: another file
    assert export.cached_sampler(other) != first


def _gesture_model() -> MotionGenerator:
    """A random model whose calibration lists the waves and the stand as done in place: the waves are its gestures."""
    from textop.generator.heading import META_KEY

    torch.manual_seed(0)
    model = MotionGenerator(cpu_config()).eval()
    model.meta[META_KEY] = {"in_place": ["wave left hand", "wave right hand", "stand"]}
    return model


def _record_samples(monkeypatch, pick) -> list:
    """``pick(args)`` of every ``sample_features`` call from now on, in order."""
    seen = []
    sample = StreamingGenerator.sample_features

    def recording(self, *args):
        seen.append(pick(args))
        return sample(self, *args)

    monkeypatch.setattr(StreamingGenerator, "sample_features", recording)
    return seen


def test_a_new_gesture_starts_at_boosted_guidance_and_eases_back(monkeypatch):
    """The onset: onset_boost times the scale on a gesture's first primitive, falling every primitive to the plain
    scale after ONSET_S; again for the next gesture (a side counts), not for the same one typed again, nor for a text
    that travels or a stand."""
    from textop.generator.stream import ONSET_S

    model = _gesture_model()
    scales = _record_samples(monkeypatch, lambda args: args[5])
    g = _gen(model, cfg_scale=4.0, onset_boost=2.0, hold_after_s=None)
    steps = int(np.ceil(ONSET_S * 50 / 8))
    for text in ["stand", "walk", "walk"] + ["wave left hand"] * (steps + 2) + ["wave right hand"] * 2:
        g.step(text)
    assert scales[:3] == [4.0, 4.0, 4.0]
    wave = np.array(scales[3 : steps + 5])
    assert wave[0] == pytest.approx(8.0) and (np.diff(wave[: steps + 1]) < 0).all()
    np.testing.assert_allclose(wave[steps:], 4.0)
    assert scales[-2] == pytest.approx(8.0) and scales[-1] < 8.0

    scales.clear()
    g = _gen(model, cfg_scale=4.0, onset_boost=1.0)
    g.step("wave left hand")
    assert scales == [4.0]
    with pytest.raises(ValueError, match="onset_boost"):
        _gen(model, onset_boost=0.5)


def test_a_gesture_draws_its_noise_at_the_gesture_temperature(monkeypatch):
    """A gesture's diffusion noises are the stream's own draws times gesture_temperature; a text that travels and a
    stand get them unscaled, and the seeded stream draws the same noises either way (so a seed stays a seed)."""
    model = _gesture_model()
    seen = _record_samples(monkeypatch, lambda args: args[2].clone())
    texts = ["stand", "walk", "wave left hand", "wave right hand"]
    for temperature in (1.0, 0.5):
        g = _gen(model, gesture_temperature=temperature, hold_after_s=None)
        for text in texts:
            g.step(text)
    for i, factor in enumerate([1.0, 1.0, 0.5, 0.5]):  # stand, walk: as drawn; the waves: scaled
        torch.testing.assert_close(seen[len(texts) + i], factor * seen[i])
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="gesture_temperature"):
            _gen(model, gesture_temperature=bad)


def test_a_sampled_stand_that_crouches_or_stoops_is_caught():
    """The stream holds a stationary command when its sampled frames crouch or stoop (textop.generator.hold)."""
    from textop.generator.hold import CROUCH_M, STOOP_RAD, crouches_or_stoops
    from textop.geometry import quat_from_euler
    from textop.motion.default_pose import default_pose_motion
    from textop.motion.features import motion_to_features
    from textop.robot import DEFAULT_ROOT_HEIGHT, JOINT_NAMES

    def features(drop=0.0, pitch=0.0, waist=0.0):
        m = default_pose_motion(8)
        m.root_pos[:, 2] = DEFAULT_ROOT_HEIGHT - drop
        m.root_quat[:] = quat_from_euler(np.zeros(8), np.full(8, pitch), np.zeros(8))
        m.dof_pos[:, JOINT_NAMES.index("waist_pitch_joint")] = waist
        return motion_to_features(m)[0]

    assert not crouches_or_stoops(features())
    assert not crouches_or_stoops(features(drop=CROUCH_M - 0.02, pitch=0.1, waist=STOOP_RAD - 0.15))
    assert crouches_or_stoops(features(drop=CROUCH_M + 0.02))
    assert crouches_or_stoops(features(pitch=0.1, waist=STOOP_RAD - 0.05))

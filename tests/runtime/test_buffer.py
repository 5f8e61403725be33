import numpy as np
from helpers import synthetic_motion

from textop.robot import DEFAULT_DOF_POS, DEFAULT_ROOT_HEIGHT
from textop.runtime.buffer import BufferConfig, MotionBuffer


def _buffer(frames=10, **kw):
    buf = MotionBuffer(BufferConfig(**kw))
    buf.reset(synthetic_motion(frames), text="stand")
    return buf


def test_append_advance_and_window():
    buf = _buffer()
    src = synthetic_motion(40, seed=1)
    assert buf.append(src.slice(0, 8), "walk", buf.epoch)
    assert buf.ahead() == 8
    w = buf.window(5)
    assert w.index == 9 and w.texts == ["stand"] + ["walk"] * 4 and not w.synthetic.any()
    assert np.allclose(w.dof_vel[2], (src.dof_pos[2] - src.dof_pos[0]) * 25)  # central difference
    assert buf.advance() == 10
    assert np.allclose(buf.window(1).dof_pos[0], src.dof_pos[0])


def test_stale_append_is_refused():
    buf = _buffer()
    epoch = buf.epoch
    buf.drop_queued()
    assert not buf.append(synthetic_motion(8), "walk", epoch)
    assert buf.append(synthetic_motion(8), "walk", buf.epoch)


def test_text_change_drops_queued_frames_beyond_margin():
    buf = _buffer(keep_on_text_change=3)
    buf.append(synthetic_motion(16, seed=2), "walk", buf.epoch)
    before = buf.epoch
    assert buf.drop_queued() == 13
    assert buf.ahead() == 3 and buf.epoch == before + 1
    assert buf.tail(3).num_frames == 3


def test_underrun_holds_then_eases_to_standing_without_jumps():
    buf = _buffer(hold_s=0.2, ease_s=0.6)
    last = buf.window(1)
    frames = []
    for _ in range(60):  # 1.2 s with no producer
        buf.advance()
        frames.append(buf.window(1))
    assert buf.underruns == 1 and all(f.synthetic[0] for f in frames)
    # holds first...
    assert np.allclose(frames[5].dof_pos, last.dof_pos)
    # ...then eases: standing within 1 s, smooth all along
    stand = frames[49]
    assert np.allclose(stand.dof_pos[0], DEFAULT_DOF_POS, atol=1e-9)
    assert np.isclose(stand.root_pos[0, 2], DEFAULT_ROOT_HEIGHT)
    dof = np.array([f.dof_pos[0] for f in frames])
    assert np.abs(np.diff(dof, axis=0)).max() < 0.05
    # the producer sees a new epoch and restarts from the standing tail
    tail = buf.tail(3)
    assert np.allclose(tail.dof_pos[-1], DEFAULT_DOF_POS)


def test_producer_resumes_after_underrun():
    buf = _buffer()
    for _ in range(20):
        buf.advance()
    epoch = buf.epoch
    assert buf.append(synthetic_motion(8), "walk", epoch)
    for _ in range(5):
        buf.advance()
    assert buf.window(1).texts == ["walk"] and not buf.window(1).synthetic[0] and buf.underruns == 1


def test_old_frames_are_trimmed():
    buf = _buffer(max_past=20)
    for _ in range(100):
        buf.advance()
    assert buf.frame(buf.current)[4] is True
    try:
        buf.frame(0)
        raise AssertionError("frame 0 should be gone")
    except IndexError as e:
        assert "not in buffer" in str(e)

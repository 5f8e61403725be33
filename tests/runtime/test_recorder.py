import numpy as np
import pytest

from textop.runtime.recorder import Recorder, load_recording


def test_record_merge_and_load(tmp_path):
    rec = Recorder(tmp_path / "run", config={"script": "walk:1"}, chunk_ticks=4)
    for i in range(10):
        rec.tick(t=i * 0.02, dof=np.full(29, i, float), text_id=i % 2)
    rec.event("command", text="walk")
    rec.close()
    data, events, config = load_recording(tmp_path / "run")
    assert data["dof"].shape == (10, 29) and np.allclose(data["dof"][:, 0], np.arange(10))
    assert events[0]["kind"] == "command" and events[0]["text"] == "walk"
    assert config == {"script": "walk:1"}


def test_crash_loses_at_most_the_open_chunk(tmp_path):
    rec = Recorder(tmp_path / "run", chunk_ticks=4)
    for i in range(10):
        rec.tick(x=i)
    rec.event("fault", reason="test")
    # no close(): the process died; a torn last line in the event log is tolerated
    with open(tmp_path / "run" / "events.jsonl", "a") as f:
        f.write('{"t": 1.0, "kind": "cut')
    data, events, _ = load_recording(tmp_path / "run")
    assert data["x"].tolist() == list(range(8)) and [e["kind"] for e in events] == ["fault"]


def test_keys_must_not_change(tmp_path):
    rec = Recorder(tmp_path / "run")
    rec.tick(a=1, b=2)
    with pytest.raises(ValueError, match="keys changed"):
        rec.tick(a=1)


def test_missing_run_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="no run folder"):
        load_recording(tmp_path / "nope")

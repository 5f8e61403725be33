import numpy as np
import pytest
from helpers import synthetic_motion

from textop.motion import Motion, MotionError, load_motion, save_motion


def test_save_load_round_trip(tmp_path):
    m = synthetic_motion(labels=[(0, 50, "walk forward"), (40, 120, "wave left hand")])
    path = save_motion(m, tmp_path / "sub" / "m.npz")
    back = load_motion(path)
    for key in ("root_pos", "root_quat", "dof_pos", "contacts"):
        assert np.array_equal(getattr(back, key), getattr(m, key))
    assert back.fps == 50 and back.labels == m.labels and back.source == m.source
    assert sorted(p.name for p in path.parent.iterdir()) == ["m.npz"]  # no temp file left behind


def test_failed_write_leaves_nothing(tmp_path, monkeypatch):
    m = synthetic_motion()
    target = tmp_path / "m.npz"

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        save_motion(m, target)
    assert list(tmp_path.iterdir()) == []


def _arrays(n=10):
    m = synthetic_motion(n)
    return dict(fps=50.0, root_pos=m.root_pos, root_quat=m.root_quat, dof_pos=m.dof_pos, contacts=m.contacts)


@pytest.mark.parametrize(
    "change,message",
    [
        (lambda a: a.update(dof_pos=a["dof_pos"][:, :28]), r"dof_pos must have shape \(T, 29\)"),
        (lambda a: a["root_pos"].__setitem__((3, 1), np.nan), "root_pos contains NaN/inf .* frame 3"),
        (lambda a: a["dof_pos"].__setitem__((5, 0), np.inf), "dof_pos contains NaN/inf"),
        (lambda a: a["root_quat"].__setitem__(2, [2.0, 0, 0, 0]), "not unit norm .* frame 2"),
        (lambda a: a.update(fps=0), "fps must be > 0"),
        (lambda a: a.update(fps=-30), "fps must be > 0"),
        (
            lambda a: a.update(
                root_pos=a["root_pos"][:1],
                root_quat=a["root_quat"][:1],
                dof_pos=a["dof_pos"][:1],
                contacts=a["contacts"][:1],
            ),
            "too short",
        ),  # fmt: skip
        (lambda a: a.update(contacts=a["contacts"] * 0.5 + 0.25), "contacts must be 0 or 1"),
        (lambda a: a.update(root_quat=a["root_quat"][:-1]), "frame counts differ"),
    ],
)
def test_validation_errors(change, message):
    a = _arrays()
    change(a)
    with pytest.raises(MotionError, match=message):
        Motion(**a)


def test_near_unit_quaternions_are_renormalised():
    a = _arrays()
    a["root_quat"] = a["root_quat"] * (1 + 5e-4)
    m = Motion(**a)
    assert np.allclose(np.linalg.norm(m.root_quat, axis=1), 1.0)


@pytest.mark.parametrize("label,message", [((0, 99, "walk"), "outside"), ((3, 3, "walk"), "outside"),
                                           ((0, 5, "  "), "non-empty"), ((0, 5), "must be")])  # fmt: skip
def test_label_validation(label, message):
    with pytest.raises(MotionError, match=message):
        Motion(**_arrays(), labels=[label])


def test_slice_clips_labels():
    m = synthetic_motion(100, labels=[(0, 30, "a"), (20, 80, "b"), (90, 100, "c")])
    s = m.slice(25, 85)
    assert s.num_frames == 60 and s.labels == [(0, 5, "a"), (0, 55, "b")]
    assert m.text_at(25) == "b" and m.text_at(85) == "" and m.text_at(95) == "c"


def test_load_errors_name_the_file(tmp_path):
    bad = tmp_path / "broken.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(MotionError, match="broken.npz"):
        load_motion(bad)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(MotionError, match="other.npz: not a textop motion file"):
        load_motion(other)

import json
import subprocess
import sys

import numpy as np
from helpers import synthetic_motion

from textop.cli.main import main
from textop.geometry import wxyz_to_xyzw
from textop.motion import load_motion, save_motion


def test_import_cli_exit_codes(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    m = synthetic_motion(40, fps=30.0)
    table = np.concatenate([m.root_pos, wxyz_to_xyzw(m.root_quat), m.dof_pos], 1)
    np.savetxt(src / "ok.csv", table, delimiter=",")
    assert main(["motion", "import", str(src), "--out", str(tmp_path / "out")]) == 0
    np.savetxt(src / "bad.csv", table[:, :30], delimiter=",")
    assert main(["motion", "import", str(src), "--out", str(tmp_path / "out2")]) == 1
    assert sorted(p.name for p in (tmp_path / "out2").iterdir()) == ["ok.npz"]


def test_info_json(tmp_path, capsys):
    path = save_motion(synthetic_motion(100, labels=[(0, 50, "walk")]), tmp_path / "m.npz")
    assert main(["motion", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == 100 and info["fps"] == 50 and info["labels"][0]["text"] == "walk"
    assert info["distance_m"] > 1.0 and 0 <= info["contact_ratio"]["left"] <= 1


def test_export_cli(tmp_path):
    path = save_motion(synthetic_motion(30), tmp_path / "m.npz")
    assert main(["motion", "export", str(path), "--format", "beyondmimic", "--out", str(tmp_path / "bm.npz")]) == 0
    assert main(["motion", "export", str(path), "--format", "csv", "--out", str(tmp_path / "m.csv")]) == 0
    assert np.loadtxt(tmp_path / "m.csv", delimiter=",").shape == (18, 36)  # 0.58 s at 30 fps
    assert (
        main(["motion", "export", str(path), "--format", "csv", "--fps", "50", "--out", str(tmp_path / "m.csv")]) == 0
    )
    assert np.loadtxt(tmp_path / "m.csv", delimiter=",").shape == (30, 36)
    assert np.load(tmp_path / "bm.npz")["fps"].dtype.kind == "f"  # a float, as mjlab's converter writes it
    assert main(["motion", "export", str(tmp_path / "missing.npz"), "--format", "csv", "--out", "x.csv"]) == 1


def test_render_gif(tmp_path):
    path = save_motion(synthetic_motion(20), tmp_path / "m.npz")
    out = tmp_path / "clip.gif"
    # A subprocess, so the GL backend is chosen before mujoco is imported.
    cmd = [sys.executable, "-m", "textop.cli.main", "motion", "render", str(path), "--out", str(out)]
    r = subprocess.run(cmd + ["--width", "160", "--height", "120", "--fps", "10"], capture_output=True, text=True)
    if "no OpenGL backend" in r.stderr:
        import pytest

        pytest.skip("no OpenGL backend on this machine")
    assert r.returncode == 0, r.stderr
    import imageio.v2 as imageio

    frames = imageio.mimread(out)
    assert len(frames) == 4 and frames[0].shape[:2] == (120, 160)
    assert np.std(frames[0][..., :3]) > 5  # an actual picture, not a blank frame
    assert load_motion(path).num_frames == 20


def test_bad_csv_messages_name_the_problem_once(tmp_path, caplog):
    table = np.zeros((20, 36))
    table[:, 6] = 1.0  # upright (xyzw)
    table[5, 10] = np.nan
    bad = tmp_path / "src" / "nan.csv"
    bad.parent.mkdir()
    np.savetxt(bad, table, delimiter=",")
    with caplog.at_level("INFO"):
        assert main(["motion", "info", str(bad)]) == 1
    assert "NaN" in caplog.text and "pickled" not in caplog.text
    caplog.clear()
    with caplog.at_level("INFO"):
        assert main(["motion", "import", str(bad.parent), "--out", str(tmp_path / "out")]) == 1
    assert caplog.text.count("contains NaN") == 1 and "not created" in caplog.text
    assert not (tmp_path / "out").exists()

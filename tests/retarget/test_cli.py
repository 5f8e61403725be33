import json

from textop.cli.main import main
from textop.motion.motion import load_motion


def test_retarget_command(tmp_path):
    from human_helpers import bandai_bvh

    src = bandai_bvh(tmp_path / "dataset-2_wave-left-hand_normal_002.bvh.gz", raise_arm="left")  # Bandai-named
    out = tmp_path / "out"
    assert main(["retarget", str(src), "--out", str(out), "--skeleton", "bandai"]) == 0
    (clip,) = out.glob("*.npz")
    m = load_motion(clip)
    assert m.fps == 50.0 and m.source.endswith(".bvh.gz")
    (row,) = json.loads((out / "quality.json").read_text())
    assert row["limit_violations"] == 0 and row["frames"] == m.num_frames


def test_retarget_command_errors(tmp_path):
    assert main(["retarget", str(tmp_path / "missing.bvh"), "--out", str(tmp_path / "o")]) == 1
    bad = tmp_path / "x.bvh"
    bad.write_text("garbage")
    assert main(["retarget", str(bad), "--out", str(tmp_path / "o")]) == 1

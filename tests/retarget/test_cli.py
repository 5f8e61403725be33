import json

from textop.cli.main import main
from textop.motion.motion import load_motion


def test_retarget_command(shared_data, tmp_path):
    src = shared_data / "human_bvh_bandai_namco/dataset-2/dataset-2_bow_normal_002.bvh.gz"
    if not src.exists():  # the dev split keeps only some dataset-2 contents
        src = next((shared_data / "human_bvh_bandai_namco/dataset-2").glob("*.bvh.gz"))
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

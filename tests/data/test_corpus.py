import json

import numpy as np
import pytest

from textop.data.corpus import BuildConfig, SegmentConfig, build_corpus, discover, segment_bounds
from textop.motion.motion import load_motion


@pytest.mark.parametrize("n", [99, 100, 500, 2000, 2001, 2500, 3945 * 5 // 3, 12258, 40000])
def test_segment_bounds(n):
    cfg = SegmentConfig()
    segs = segment_bounds(n, cfg)
    if n < cfg.min_frames:
        assert segs == []
        return
    assert segs[0][0] == 0 and segs[-1][1] == n
    for s, e in segs:
        assert cfg.min_frames <= e - s <= cfg.max_frames
    for (_s0, e0), (s1, _) in zip(segs, segs[1:], strict=False):
        assert 50 <= e0 - s1 <= 200


def _small_source(shared_data, tmp_path, wave="wave-left-hand"):
    """A shared-data-shaped folder of symlinks: two Bandai clips and one ASAP G1 clip."""
    src = tmp_path / "src"
    bandai = src / "human_bvh_bandai_namco" / "dataset-2"
    bandai.mkdir(parents=True)
    for name in (f"dataset-2_{wave}_normal_002.bvh.gz", "dataset-2_walk_normal_002.bvh.gz"):
        (bandai / name).symlink_to(shared_data / "human_bvh_bandai_namco" / "dataset-2" / name)
    asap = src / "g1_asap_23dof"
    asap.mkdir()
    name = "0-motions_raw_tairantestbed_smpl_video_kick_level1_filter_amass.pkl"
    (asap / name).symlink_to(shared_data / "g1_asap_23dof" / name)
    return src


def _constructed_source(tmp_path):
    """A shared-data-shaped folder of constructed Bandai-named BVHs (tests/human_helpers.py): a wave and a walk."""
    from human_helpers import bandai_bvh

    bandai = tmp_path / "src" / "human_bvh_bandai_namco" / "dataset-2"
    bandai.mkdir(parents=True)
    bandai_bvh(bandai / "dataset-2_wave-left-hand_normal_002.bvh.gz", frames=160, raise_arm="left")
    bandai_bvh(bandai / "dataset-2_walk_normal_002.bvh.gz", frames=200, walk=0.6)
    return tmp_path / "src"


def test_build_cache_and_mirror(tmp_path):
    from human_helpers import bandai_bvh

    src = _constructed_source(tmp_path)
    out = tmp_path / "corpus"
    jobs = discover(src)
    assert {j.group for j in jobs} == {"bandai"} and len(jobs) == 2
    s1 = build_corpus(src, out, BuildConfig(), progress=False)
    assert s1["files_rebuilt"] == 2 and s1["clips"] == 2 and not s1["errors"]
    manifest = json.loads((out / "manifest.json").read_text())
    wave = next(e for e in manifest if "wave" in e["name"])
    assert "wave left hand" in {lab[2] for lab in wave["labels"]}
    assert "wave right hand" in {lab[2] for lab in wave["mirrored_labels"]}
    assert wave["quality"]["limit_violations"] == 0 and wave["license"].startswith("CC BY-NC")
    clip = load_motion(out / wave["outputs"]["clip"])
    mirrored = load_motion(out / wave["outputs"]["mirrored"])
    np.testing.assert_allclose(mirrored.root_pos[:, 1], -clip.root_pos[:, 1])
    assert clip.source == mirrored.source  # same source: the generator's split keeps them together
    for rel in wave["outputs"]["tracker"]:
        assert 100 <= load_motion(out / rel).num_frames <= 2000
    assert s1["label_hours"] and abs(sum(s1["label_hours"].values()) - s1["hours"]) < 1e-3

    s2 = build_corpus(src, out, BuildConfig(), progress=False)
    assert s2["files_rebuilt"] == 0 and s2["clips"] == 2

    # A changed source: only it is redone, and the outputs of the removed one disappear.
    (src / "human_bvh_bandai_namco" / "dataset-2" / "dataset-2_wave-left-hand_normal_002.bvh.gz").unlink()
    bandai_bvh(src / "human_bvh_bandai_namco" / "dataset-2" / "dataset-2_wave-right-hand_normal_002.bvh.gz",
               frames=160, raise_arm="right")  # fmt: skip
    s3 = build_corpus(src, out, BuildConfig(), progress=False)
    assert s3["files_rebuilt"] == 1
    assert not (out / wave["outputs"]["clip"]).exists()


def test_report_html(shared_data, tmp_path):
    from textop.data.report import write_report

    src = _small_source(shared_data, tmp_path)
    out = tmp_path / "corpus"
    build_corpus(src, out, BuildConfig(mirror=False), progress=False)
    page = write_report(out, tmp_path / "r" / "report.html", gifs=0).read_text()
    assert "wave left hand" in page and "Retargeting quality (2 clips" in page and "<svg" in page
    walk = next(e for e in json.loads((out / "manifest.json").read_text()) if "walk" in e["name"])
    assert walk["feet"]["swing_clearance_cm"] > 1.5  # every clip carries its foot figures
    summary = json.loads((out / "summary.json").read_text())
    assert summary["feet"]["bandai"]["clips"] == 1  # the walk; the wave's feet hardly move
    page = write_report(out, tmp_path / "r" / "report.html", gifs=0, compare=out).read_text()
    assert "Foot plausibility per source" in page and "bandai (compared build)" in page
    with pytest.raises(FileNotFoundError):
        write_report(tmp_path / "nothing", tmp_path / "x.html")
    with pytest.raises(FileNotFoundError, match="--compare"):
        write_report(out, tmp_path / "x.html", compare=tmp_path / "nothing")

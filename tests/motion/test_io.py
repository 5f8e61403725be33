import gzip
import re

import joblib
import numpy as np
import pytest
from helpers import synthetic_motion

from textop.geometry import wxyz_to_xyzw
from textop.motion import MotionError, load_motion
from textop.motion.io import export_motion, import_motions, read_motions
from textop.motion.resample import resample, resample_times
from textop.robot import DOF23_INDEX


def _csv_table(m, order="xyzw"):
    q = wxyz_to_xyzw(m.root_quat) if order == "xyzw" else m.root_quat
    return np.concatenate([m.root_pos, q, m.dof_pos], axis=1)


@pytest.mark.parametrize("n_in", [31, 100, 7146])
def test_30_to_50_hz_frame_counts(n_in):
    n_out = len(resample_times(n_in, 30.0, 50.0))
    assert n_out == (n_in - 1) * 5 // 3 + 1


def test_resample_keeps_endpoints_and_interpolates():
    m = synthetic_motion(31, fps=30.0, labels=[(3, 30, "walk")])
    r = resample(m, 50.0)
    assert r.num_frames == 51 and r.fps == 50.0
    assert np.allclose(r.root_pos[0], m.root_pos[0]) and np.allclose(r.root_pos[-1], m.root_pos[-1])
    assert np.allclose(r.dof_pos[5], m.dof_pos[3])  # t = 0.1 s in both
    assert r.labels == [(5, 50, "walk")]


def test_csv_import_xyzw_and_gz(tmp_path):
    m = synthetic_motion(60, fps=30.0)
    path = tmp_path / "clip.csv.gz"
    with gzip.open(path, "wt") as f:
        np.savetxt(f, _csv_table(m), delimiter=",")
    [(name, out)] = read_motions(path)
    assert name == "clip" and out.fps == 50 and out.num_frames == 99
    assert np.allclose(np.abs(np.sum(out.root_quat[0] * m.root_quat[0])), 1)


def test_csv_quaternion_order_guess_and_override(tmp_path):
    m = synthetic_motion(60, fps=50.0, turn=2.0)
    path = tmp_path / "wxyz.csv"
    np.savetxt(path, _csv_table(m, "wxyz"), delimiter=",")
    [(_, auto)] = read_motions(path, fps_in=50)
    [(_, forced)] = read_motions(path, quat="wxyz", fps_in=50)
    assert np.allclose(auto.root_quat, forced.root_quat)
    assert np.allclose(np.abs(np.sum(forced.root_quat * m.root_quat, axis=1)), 1)


def test_pkl_23_dof_import(tmp_path):
    m = synthetic_motion(45, fps=30.0)
    data = {"clipA": {"root_trans_offset": m.root_pos, "root_rot": wxyz_to_xyzw(m.root_quat),
                      "dof": m.dof_pos[:, DOF23_INDEX], "fps": 30}}  # fmt: skip
    joblib.dump(data, tmp_path / "a.pkl")
    [(name, out)] = read_motions(tmp_path / "a.pkl")
    assert name == "a" and out.num_frames == 74
    wrists = [i for i in range(29) if i not in DOF23_INDEX]
    assert np.all(out.dof_pos[:, wrists] == 0)
    assert np.allclose(out.dof_pos[0, DOF23_INDEX], m.dof_pos[0, DOF23_INDEX])


def test_beyondmimic_export_import_round_trip(tmp_path):
    m = synthetic_motion(80)
    path = export_motion(m, "beyondmimic", tmp_path / "bm.npz")
    with np.load(path) as z:
        assert z["body_pos_w"].shape == (80, 30, 3) and z["body_quat_w"].shape == (80, 30, 4)
        assert z["joint_pos"].shape == (80, 29) and int(z["fps"][0]) == 50
    [(_, back)] = read_motions(path)
    assert np.abs(back.root_pos - m.root_pos).max() < 1e-9
    assert np.abs(back.dof_pos - m.dof_pos).max() < 1e-9


def test_csv_export_import_round_trip(tmp_path, caplog):
    m = synthetic_motion(201)  # 4.00 s at 50 Hz
    path = export_motion(m, "csv", tmp_path / "m.csv", fps=50)
    [(_, back)] = read_motions(path, fps_in=50, quat="xyzw")
    assert np.abs(back.dof_pos - m.dof_pos).max() < 1e-6
    # Default: 30 fps like Unitree's/LAFAN1's files, marked in the file and read back as 30 (it came back as
    # 6.64 s when the file was written at 50 and read at an assumed 30).
    path = export_motion(m, "csv", tmp_path / "m30.csv")
    assert "fps 30" in path.read_text().splitlines()[0] and len(path.read_text().splitlines()) == 1 + 121
    [(_, back)] = read_motions(path)
    assert back.duration == pytest.approx(m.duration, abs=0.02)
    unmarked = tmp_path / "plain.csv"
    unmarked.write_text("\n".join(path.read_text().splitlines()[1:]))
    with caplog.at_level("INFO"):
        read_motions(unmarked)
    assert "assuming 30 fps" in caplog.text


def _write_bad_files(d):
    good = synthetic_motion(40, fps=30.0)
    np.savetxt(d / "good.csv", _csv_table(good), delimiter=",")
    np.savetxt(d / "cols.csv", _csv_table(good)[:, :35], delimiter=",")
    t = _csv_table(good)
    t[4, 10] = np.nan
    np.savetxt(d / "nan.csv", t, delimiter=",")
    t = _csv_table(good)
    t[7, 3:7] = [0.5, 0.5, 0.5, 2.0]
    np.savetxt(d / "quat.csv", t, delimiter=",")
    np.savetxt(d / "short.csv", _csv_table(good)[:1], delimiter=",")
    (d / "garbage.pkl").write_bytes(b"\x00not a pickle")
    joblib.dump({"x": {"root_trans_offset": np.zeros((5, 3))}}, d / "missing.pkl")


def test_bad_inputs_report_and_write_nothing(tmp_path):
    src, out = tmp_path / "src", tmp_path / "out"
    src.mkdir()
    _write_bad_files(src)
    report = import_motions([src], out, progress=False)
    assert [p.name for p in report.written] == ["good.npz"]
    assert sorted(p.name for p in out.iterdir()) == ["good.npz"]
    messages = "\n".join(report.errors)
    expected_errors = [
        "cols.csv: row 1 has 35 columns, expected 36",
        "nan.csv: .*NaN",
        "quat.csv: .*not unit norm",
        "short.csv: too short",
        "garbage.pkl: cannot unpickle",
        "missing.pkl: .*missing root_rot",
    ]
    for expected in expected_errors:
        assert any(re.search(expected, e) for e in report.errors), (expected, messages)
    assert len(report.errors) == 6


def test_non_motion_file_is_refused(tmp_path):
    p = tmp_path / "smpl.npz"
    np.savez(p, trans=np.zeros((3, 3)), poses=np.zeros((3, 72)))
    with pytest.raises(MotionError, match="smpl.npz: not a G1 motion file.*retarget"):
        read_motions(p)


def test_import_real_sources(shared_data, tmp_path):
    srcs = {
        "lafan": shared_data / "g1_lafan1_unitree" / "walk2_subject1.csv.gz",
        "asap": shared_data / "g1_asap_23dof" / "0-motions_raw_tairantestbed_smpl_video_walk_level1_filter_amass.pkl",
        "pbhc": shared_data / "g1_pbhc_23dof" / "Side_kick.pkl",
        "holosoma": shared_data / "g1_holosoma_omomo_50fps" / "sub3_largebox_003_mj.npz",
        "kimodo": shared_data / "g1_kimodo_GENERATED_not_mocap" / "output_walk.csv",
    }
    for kind, path in srcs.items():
        [(_, m)] = read_motions(path)
        assert m.fps == 50 and m.num_frames > 50, kind
        # Every source stands upright (right quaternion order) at a plausible pelvis height.
        from textop.geometry import quat_to_matrix

        assert np.median(quat_to_matrix(m.root_quat)[:, 2, 2]) > 0.8, kind
        assert 0.4 < np.median(m.root_pos[:, 2]) < 1.0, kind
    raw = np.loadtxt(srcs["lafan"], delimiter=",")
    assert read_motions(srcs["lafan"])[0][1].num_frames == (len(raw) - 1) * 5 // 3 + 1


def test_import_all_lafan_clips(shared_data, tmp_path):
    report = import_motions([shared_data / "g1_lafan1_unitree"], tmp_path, progress=False)
    assert report.errors == [] and len(report.written) == 16
    m = load_motion(tmp_path / "run2_subject1.npz")
    assert m.fps == 50 and "run2_subject1" in m.source


def test_mjlab_motion_loader_reads_our_beyondmimic_npz(tmp_path):
    """mjlab's own tracking-task loader on our export (needs mjlab's full install, which scripts/setup avoids)."""
    try:
        from mjlab.tasks.tracking.mdp.commands import MotionLoader
    except Exception as e:  # mjlab installed --no-deps: its imports (warp, ...) are missing
        pytest.skip(f"mjlab's full install is absent ({type(e).__name__}: {e})")
    import torch

    m = synthetic_motion(80)
    path = export_motion(m, "beyondmimic", tmp_path / "bm.npz")
    loader = MotionLoader(str(path), torch.tensor([0, 15]))
    assert loader.time_step_total == 80 and tuple(loader.body_pos_w.shape) == (80, 2, 3)
    np.testing.assert_allclose(loader.joint_pos.numpy(), m.dof_pos, atol=1e-5)

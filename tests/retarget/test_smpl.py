import numpy as np
import pytest

from textop.retarget.skeleton import SkeletonError
from textop.retarget.smpl import model_file, read_amass_npz, read_phc_pkl


def test_missing_smpl_model_names_the_file(tmp_path, monkeypatch):
    monkeypatch.delenv("TEXTOP_SMPL_DIR", raising=False)
    with pytest.raises(SkeletonError, match="SMPL_NEUTRAL.pkl"):
        model_file(None, "neutral")
    with pytest.raises(SkeletonError, match=r"smpl/SMPL_MALE\.pkl"):
        model_file(tmp_path, "male")
    (tmp_path / "smpl").mkdir()
    (tmp_path / "smpl" / "SMPL_FEMALE.npz").write_bytes(b"x")
    assert model_file(tmp_path, "female").name == "SMPL_FEMALE.npz"


def test_amass_npz_without_model(tmp_path, monkeypatch):
    """An AMASS-shaped file (trans, poses, betas, gender) needs the SMPL body model: the error names it."""
    monkeypatch.delenv("TEXTOP_SMPL_DIR", raising=False)
    npz = tmp_path / "amass.npz"
    np.savez(npz, trans=np.zeros((4, 3)), poses=np.zeros((4, 156)), betas=np.zeros(16), gender="neutral",
             mocap_framerate=np.array(30.0))  # fmt: skip
    with pytest.raises(SkeletonError, match="SMPL_"):
        read_amass_npz(npz)


def test_not_amass(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, a=np.zeros(3))
    with pytest.raises(SkeletonError, match="missing trans, poses"):
        read_amass_npz(p)


def test_phc_pickles(tmp_path):
    from human_helpers import phc_pickle

    (h,) = read_phc_pkl(phc_pickle(tmp_path / "walk.pkl", walk=0.5))
    assert h.skeleton == "smpl" and h.positions.shape[1:] == (24, 3) and h.fps == 30
    assert h.joint("Head")[:, 2].mean() > h.joint("L_Ankle")[:, 2].mean() + 1.0  # z-up
    with pytest.raises(SkeletonError, match="all zero"):
        read_phc_pkl(phc_pickle(tmp_path / "empty.pkl", zero=True))


def test_phc_retarget(tmp_path):
    """A constructed PHC pickle through the file path: the SMPL skeleton detected, the IK on its targets."""
    from human_helpers import phc_pickle

    from textop.retarget.pipeline import retarget_file

    (r,) = retarget_file(phc_pickle(tmp_path / "walk.pkl", frames=90, walk=0.4))
    assert r.quality.limit_violations == 0 and r.quality.penetration_cm < 1.0 and r.quality.ee_error_cm < 5
    assert r.motion.root_pos[-1, 0] - r.motion.root_pos[0, 0] > 0.5

import numpy as np
import pytest

from textop.retarget.asf import read_asf_amc
from textop.retarget.bvh import read_bvh
from textop.retarget.skeleton import SkeletonError

BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 50 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 30 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.02
0 100 0 90 0 0 90 0 0
0 100 0 90 90 0 0 0 0
"""


def test_bvh_channel_order_units_and_up(tmp_path):
    p = tmp_path / "chain.bvh"
    p.write_text(BVH)
    h = read_bvh(p, up="y", unit="cm")
    assert h.joint_names == ["Hips", "Chest", "Chest_end"] and h.parents == [-1, 0, 1]
    assert h.fps == pytest.approx(50.0)
    # frame 0: root Rz(90), chest Rx(90): y-up cm (0,100,0), (-50,100,0), (-50,100,30) -> z-up m (x, -z, y)
    np.testing.assert_allclose(h.positions[0], [[0, 0, 1], [-0.5, 0, 1], [-0.5, -0.3, 1]], atol=1e-9)
    # frame 1: root Z then X (intrinsic, as listed): chest at y-up (0,100,50) -> (0,-0.5,1)
    np.testing.assert_allclose(h.positions[1, 1], [0, -0.5, 1], atol=1e-9)
    hz = read_bvh(p, up="z", unit="m")
    np.testing.assert_allclose(hz.positions[0, 1], [-50, 100, 0], atol=1e-9)
    q = h.orientations
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-9)


def test_bvh_bad_inputs(tmp_path):
    p = tmp_path / "bad.bvh"
    p.write_text(
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Wrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1\n2\n"
    )
    with pytest.raises(SkeletonError, match="unknown channel"):
        read_bvh(p)
    p.write_text("not a bvh")
    with pytest.raises(SkeletonError, match="not a BVH"):
        read_bvh(p)
    p.write_text(BVH.replace("0 100 0 90 90 0 0 0 0\n", ""))
    with pytest.raises(SkeletonError, match="values for 2 frames"):
        read_bvh(p)


ASF = """:version 1.10
:name test
:units
  mass 1.0
  length 1
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lfemur
     direction 0 -1 0
     length 10
     axis 0 0 0 XYZ
    dof rx
  end
  begin
     id 2
     name ltibia
     direction 0 -1 0
     length 5
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root lfemur
    lfemur ltibia
  end
"""

AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 0 0 0 0 0 0
lfemur 0
2
root 0 0 0 0 0 0
lfemur 90
"""


def test_asf_amc_chain(tmp_path):
    (tmp_path / "t.asf").write_text(ASF)
    (tmp_path / "t_01.amc").write_text(AMC)
    h = read_asf_amc(tmp_path / "t.asf", tmp_path / "t_01.amc", fps=120)
    assert h.joint_names == ["root", "lfemur", "ltibia"]
    inch = 0.0254
    # frame 0: femur hangs down (-y in y-up -> -z in z-up); the knee is 10 inches below the hip
    np.testing.assert_allclose(h.positions[0, 2], [0, 0, -10 * inch], atol=1e-9)
    # frame 1: rx 90 swings the femur to +z (y-up), i.e. -y in z-up
    np.testing.assert_allclose(h.positions[1, 2], [0, 10 * inch, 0], atol=1e-9)


def test_real_bandai_and_cmu(shared_data):
    from textop.retarget.asf import find_asf

    h = read_bvh(shared_data / "human_bvh_bandai_namco/dataset-2/dataset-2_wave-left-hand_normal_002.bvh.gz")
    assert h.skeleton == "bandai" and h.meta["up"] == "y" and h.meta["metres_per_unit"] == 0.01
    head = h.joint("Head")[:, 2]
    assert 1.3 < np.median(head) < 1.9  # a human-sized, upright body
    amc = shared_data / "human_cmu_asfamc/03/03_01.amc.gz"
    c = read_asf_amc(find_asf(amc), amc)
    assert c.skeleton == "cmu" and c.fps == 120
    shin = np.linalg.norm(c.joint("ltibia") - c.joint("lfoot"), axis=1)
    assert np.ptp(shin) < 1e-9 and 0.3 < shin[0] < 0.55

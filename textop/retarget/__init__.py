"""Human mocap -> G1: skeleton readers (BVH, ASF/AMC, SMPL), mapping tables, mink IK, quality figures.

Entry points: ``read_human(path)`` and ``retarget_file(path)`` (-> Motion at 50 Hz + Quality per clip).
"""

from textop.retarget.pipeline import RetargetConfig, RetargetResult, retarget_file, retarget_human
from textop.retarget.readers import read_human
from textop.retarget.skeleton import HumanMotion, SkeletonError

__all__ = [
    "HumanMotion", "RetargetConfig", "RetargetResult", "SkeletonError", "read_human", "retarget_file",
    "retarget_human",
]  # fmt: skip

import numpy as np
import pytest
import torch

from textop.geometry import quat_normalize
from textop.robot import (
    ACTION_SCALE,
    BODY_MIRROR_PERM,
    BODY_NAMES,
    DAMPING,
    DEFAULT_DOF_POS,
    DEFAULT_ROOT_HEIGHT,
    EFFORT_LIMIT,
    FEET_BODIES,
    JOINT_NAMES,
    KEY_BODIES,
    MIRROR_PERM,
    MIRROR_SIGN,
    STIFFNESS,
    TorchFK,
    body_index,
    fk_mujoco,
    joint_limits,
    load_model,
)  # fmt: skip


def test_model_tables_match_the_mjcf():
    model = load_model()
    assert model.nq == 7 + 29 and model.nu == 0
    assert [model.joint(i).name for i in range(1, model.njnt)] == list(JOINT_NAMES)
    assert [model.body(i).name for i in range(1, model.nbody)] == list(BODY_NAMES)
    leg = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
    assert JOINT_NAMES[:12] == tuple(f"{side}_{n}_joint" for side in ("left", "right") for n in leg)
    assert JOINT_NAMES[12:15] == ("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint")
    assert len(KEY_BODIES) == 14 and set(KEY_BODIES) <= set(BODY_NAMES)
    assert set(FEET_BODIES) <= set(BODY_NAMES)
    with pytest.raises(KeyError, match="unknown G1 body 'nose'"):
        body_index(["nose"])


def test_limits_and_default_pose():
    lim = joint_limits()
    assert lim.shape == (29, 2) and np.all(lim[:, 0] < lim[:, 1])
    soft = joint_limits(soft=True)
    assert np.all(soft[:, 0] > lim[:, 0]) and np.all(soft[:, 1] < lim[:, 1])
    assert np.all((DEFAULT_DOF_POS >= lim[:, 0]) & (DEFAULT_DOF_POS <= lim[:, 1]))
    pos, _ = fk_mujoco(np.array([[0, 0, DEFAULT_ROOT_HEIGHT]]), np.array([[1.0, 0, 0, 0]]), DEFAULT_DOF_POS[None])
    ankle_z = pos[0, body_index(FEET_BODIES), 2]
    assert np.all((ankle_z > 0.0) & (ankle_z < 0.1)), ankle_z  # standing: ankles just above the floor


def test_actuated_model_gains():
    model = load_model(floor=True, actuators=True)
    assert model.nu == 29
    assert np.allclose(model.actuator_gainprm[:, 0], STIFFNESS)
    assert np.allclose(-model.actuator_biasprm[:, 2], DAMPING)
    assert np.allclose(model.actuator_forcerange[:, 1], EFFORT_LIMIT)
    assert np.isclose(STIFFNESS[JOINT_NAMES.index("left_knee_joint")], 99.0984, atol=1e-3)
    assert np.isclose(ACTION_SCALE[0], 0.25 * 88 / 40.1792, atol=1e-4)


def test_mirror_map_is_an_involution():
    assert np.array_equal(MIRROR_PERM[MIRROR_PERM], np.arange(29))
    assert np.array_equal(BODY_MIRROR_PERM[BODY_MIRROR_PERM], np.arange(30))
    assert JOINT_NAMES[MIRROR_PERM[JOINT_NAMES.index("left_elbow_joint")]] == "right_elbow_joint"
    assert MIRROR_SIGN[JOINT_NAMES.index("waist_yaw_joint")] == -1
    assert MIRROR_SIGN[JOINT_NAMES.index("left_knee_joint")] == 1
    assert np.allclose((DEFAULT_DOF_POS[MIRROR_PERM] * MIRROR_SIGN), DEFAULT_DOF_POS)  # the stance is symmetric


def _random_states(n=64, seed=0):
    rng = np.random.default_rng(seed)
    lim = joint_limits()
    return (
        rng.normal(size=(n, 3)),
        quat_normalize(rng.normal(size=(n, 4))),
        rng.uniform(lim[:, 0], lim[:, 1], (n, 29)),
    )


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-9), (torch.float32, 1e-5)])
def test_torch_fk_agrees_with_mujoco(dtype, tol):
    rp, rq, q = _random_states()
    pos, quat = fk_mujoco(rp, rq, q)
    fk = TorchFK(dtype=dtype)
    tpos, tquat = fk(*(torch.tensor(a, dtype=dtype) for a in (rp, rq, q)))
    assert np.abs(tpos.numpy() - pos).max() < tol
    assert np.allclose(np.abs(np.sum(tquat.numpy() * quat, axis=-1)), 1, atol=10 * tol)


def test_torch_fk_is_differentiable_and_batched():
    rp, rq, q = _random_states(6)
    dof = torch.tensor(q.reshape(2, 3, 29), requires_grad=True)
    pos, _ = TorchFK(dtype=torch.float64)(torch.tensor(rp.reshape(2, 3, 3)), torch.tensor(rq.reshape(2, 3, 4)), dof)
    assert pos.shape == (2, 3, 30, 3)
    pos[..., body_index(["left_wrist_yaw_link"])[0], 2].sum().backward()
    grad = dof.grad.reshape(6, 29)
    assert torch.all(grad[:, JOINT_NAMES.index("left_elbow_joint")] != 0)
    assert torch.all(grad[:, JOINT_NAMES.index("right_elbow_joint")] == 0)

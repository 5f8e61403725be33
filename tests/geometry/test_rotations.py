import numpy as np
import pytest
import torch

from textop.geometry import (
    matrix_from_6d,
    matrix_to_quat,
    quat_angle,
    quat_conj,
    quat_continuous,
    quat_from_axis_angle,
    quat_from_euler,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_to_6d,
    quat_to_axis_angle,
    quat_to_euler,
    quat_to_matrix,
    rotate_z,
    slerp,
    wxyz_to_xyzw,
    xyzw_to_wxyz,
)  # fmt: skip

rng = np.random.default_rng(0)
Q = quat_normalize(rng.normal(size=(200, 4)))
V = rng.normal(size=(200, 3))


def same_rotation(a, b, atol=1e-9):
    return np.allclose(np.abs(np.sum(a * b, axis=-1)), 1.0, atol=atol)


def test_euler_round_trip_and_convention():
    r, p, y = quat_to_euler(Q)
    assert same_rotation(quat_from_euler(r, p, y), Q)
    # Intrinsic z-y'-x'': R = Rz(yaw) Ry(pitch) Rx(roll).
    z = quat_from_axis_angle(np.array([0.0, 0, 1]), y)
    yq = quat_from_axis_angle(np.array([0.0, 1, 0]), p)
    x = quat_from_axis_angle(np.array([1.0, 0, 0]), r)
    assert same_rotation(quat_mul(quat_mul(z, yq), x), Q)


def test_rotate_matches_matrix_and_inverse():
    m = quat_to_matrix(Q)
    assert np.allclose(quat_rotate(Q, V), np.einsum("nij,nj->ni", m, V))
    assert np.allclose(quat_rotate(quat_conj(Q), quat_rotate(Q, V)), V)
    assert same_rotation(matrix_to_quat(m), Q)
    assert np.allclose(quat_to_6d(Q)[:, :3], m[:, :, 0])
    assert np.allclose(matrix_from_6d(quat_to_6d(Q)), m)
    assert torch.allclose(matrix_from_6d(torch.from_numpy(quat_to_6d(Q))), torch.from_numpy(m))


def test_axis_angle_round_trip():
    rv = quat_to_axis_angle(Q)
    assert np.all(np.linalg.norm(rv, axis=-1) <= np.pi + 1e-9)
    angle = np.linalg.norm(rv, axis=-1)
    assert same_rotation(quat_from_axis_angle(rv / angle[:, None], angle), Q)
    assert np.allclose(quat_angle(Q, Q), 0, atol=1e-6)


def test_torch_matches_numpy():
    qt, vt = torch.tensor(Q), torch.tensor(V)
    assert np.allclose(quat_rotate(qt, vt).numpy(), quat_rotate(Q, V))
    for a, b in zip(quat_to_euler(qt), quat_to_euler(Q), strict=True):
        assert np.allclose(a.numpy(), b)
    assert np.allclose(rotate_z(torch.tensor(0.3), vt).numpy(), rotate_z(np.float64(0.3), V))


def test_slerp_endpoints_midpoint_and_hemisphere():
    a, b = Q[:50], Q[50:100]
    assert same_rotation(slerp(a, b, np.zeros(50)), a)
    assert same_rotation(slerp(a, b, np.ones(50)), b)
    mid = slerp(a, b, np.full(50, 0.5))
    assert np.allclose(quat_angle(a, mid), quat_angle(mid, b), atol=1e-7)
    flipped = Q.copy()
    flipped[1::2] *= -1
    cont = quat_continuous(flipped)
    assert same_rotation(cont, Q)
    assert np.allclose(np.abs(np.sum(cont * Q, axis=-1)), 1.0)


def test_order_conversion():
    assert np.allclose(xyzw_to_wxyz(wxyz_to_xyzw(Q)), Q)
    assert np.allclose(xyzw_to_wxyz(np.array([0.0, 0, 0, 1])), [1, 0, 0, 0])


@pytest.mark.parametrize("yaw", [3.1, -3.1, 0.0])
def test_quat_continuous_keeps_consecutive_dots_positive(yaw):
    q = quat_from_euler(np.zeros(100), np.zeros(100), np.linspace(0, 4 * np.pi, 100) + yaw)
    q[::3] *= -1
    c = quat_continuous(q)
    assert np.all(np.sum(c[1:] * c[:-1], axis=-1) > 0)

"""Batched rotation math shared by every layer (numpy arrays or torch tensors, same code).

Conventions: quaternions are wxyz and unit norm; Euler angles are intrinsic z-y'-x''
(R = Rz(yaw) @ Ry(pitch) @ Rx(roll)); vectors are (..., 3).
"""

from __future__ import annotations

from typing import Any

import numpy as np

Array = Any  # np.ndarray or torch.Tensor


def array_namespace(x: Array):
    """Return the array namespace (numpy or torch) of ``x``, importing torch only if it is in use."""
    if type(x).__module__.startswith("torch"):
        import torch

        return torch
    return np


def _broadcast(xp, a, b):
    shape = np.broadcast_shapes(tuple(a.shape), tuple(b.shape))
    if xp is np:
        return np.broadcast_to(a, shape), np.broadcast_to(b, shape)
    return a.expand(shape), b.expand(shape)


def _stack(xp, items, axis=-1):
    return xp.stack(items, axis=axis)


def quat_mul(a: Array, b: Array) -> Array:
    """Hamilton product a * b."""
    xp = array_namespace(a)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return _stack(
        xp,
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
    )


def quat_conj(q: Array) -> Array:
    xp = array_namespace(q)
    return _stack(xp, [q[..., 0], -q[..., 1], -q[..., 2], -q[..., 3]])


def quat_normalize(q: Array) -> Array:
    xp = array_namespace(q)
    return q / xp.linalg.norm(q, axis=-1, keepdims=True)


def _cross(xp, a: Array, b: Array) -> Array:
    """a x b over the last axis; spelled out because np.cross costs ~70 us per call on small arrays
    (the 50 Hz runtime calls it a dozen times per step)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return _stack(xp, [ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def quat_rotate(q: Array, v: Array) -> Array:
    """Rotate vectors v by unit quaternions q (broadcasting over leading dims)."""
    xp = array_namespace(q)
    w = q[..., :1]
    u = q[..., 1:]
    u, v = _broadcast(xp, u, v)
    t = 2.0 * _cross(xp, u, v)
    return v + w * t + _cross(xp, u, t)


def quat_rotate_inverse(q: Array, v: Array) -> Array:
    return quat_rotate(quat_conj(q), v)


def quat_to_matrix(q: Array) -> Array:
    """(..., 4) wxyz -> (..., 3, 3)."""
    xp = array_namespace(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        _stack(xp, [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
        _stack(xp, [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
        _stack(xp, [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]),
    ]
    return _stack(xp, rows, axis=-2)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 4) wxyz with w >= 0 (numpy; used at data edges only)."""
    from scipy.spatial.transform import Rotation

    m = np.asarray(m, dtype=np.float64)
    q = xyzw_to_wxyz(Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat())
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(*m.shape[:-2], 4)


def matrix_to_6d(m: Array) -> Array:
    """First two columns of a rotation matrix, flattened column-major (BeyondMimic's 6D)."""
    xp = array_namespace(m)
    return xp.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1)


def matrix_from_6d(d6: Array) -> Array:
    """Inverse of ``matrix_to_6d``: (..., 6) -> (..., 3, 3) by Gram-Schmidt (exact for a valid 6D)."""
    xp = array_namespace(d6)
    a, b = d6[..., :3], d6[..., 3:]
    x = a / xp.linalg.norm(a, axis=-1, keepdims=True)
    b = b - (x * b).sum(-1, keepdims=True) * x
    y = b / xp.linalg.norm(b, axis=-1, keepdims=True)
    return _stack(xp, [x, y, _cross(xp, x, y)], axis=-1)


def quat_to_6d(q: Array) -> Array:
    return matrix_to_6d(quat_to_matrix(q))


def quat_from_axis_angle(axis: Array, angle: Array) -> Array:
    """axis (..., 3) unit, angle (...) rad."""
    xp = array_namespace(axis)
    half = angle[..., None] * 0.5
    return xp.concatenate([xp.cos(half), axis * xp.sin(half)], axis=-1)


def quat_positive_w(q: Array) -> Array:
    """The same rotation with w >= 0 (one hemisphere: q and -q are one rotation)."""
    xp = array_namespace(q)
    return q * xp.where(q[..., :1] < 0, -1.0, 1.0)


def quat_to_axis_angle(q: Array) -> Array:
    """Rotation vector (..., 3) of the shortest rotation represented by q."""
    xp = array_namespace(q)
    q = quat_positive_w(q)
    v = q[..., 1:]
    s = xp.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * xp.atan2(s, q[..., :1])
    scale = xp.where(s > 1e-9, angle / xp.clip(s, 1e-12, None), 2.0 * xp.ones_like(s))
    return v * scale


def quat_angle(a: Array, b: Array) -> Array:
    """Geodesic angle (rad) between orientations a and b."""
    xp = array_namespace(a)
    rv = quat_to_axis_angle(quat_mul(quat_conj(a), b))
    return xp.linalg.norm(rv, axis=-1)


def quat_from_euler(roll: Array, pitch: Array, yaw: Array) -> Array:
    """Intrinsic z-y'-x'' Euler angles -> wxyz (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    xp = array_namespace(roll)
    cr, sr = xp.cos(roll * 0.5), xp.sin(roll * 0.5)
    cp, sp = xp.cos(pitch * 0.5), xp.sin(pitch * 0.5)
    cy, sy = xp.cos(yaw * 0.5), xp.sin(yaw * 0.5)
    return _stack(
        xp,
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
    )


def quat_to_euler(q: Array) -> tuple[Array, Array, Array]:
    """wxyz -> (roll, pitch, yaw), intrinsic z-y'-x''; yaw in (-pi, pi]."""
    xp = array_namespace(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = xp.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    sinp = xp.clip(2 * (w * y - z * x), -1.0, 1.0)
    pitch = xp.asin(sinp)
    yaw = xp.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def yaw_quat(yaw: Array) -> Array:
    """Rotation about z by ``yaw``."""
    xp = array_namespace(yaw)
    zero = xp.zeros_like(yaw)
    return _stack(xp, [xp.cos(yaw * 0.5), zero, zero, xp.sin(yaw * 0.5)])


def quat_yaw(q: Array) -> Array:
    """Heading (yaw of the intrinsic z-y'-x'' decomposition)."""
    return quat_to_euler(q)[2]


def rotate_z(yaw: Array, v: Array) -> Array:
    """Rotate (..., 3) vectors by Rz(yaw)."""
    xp = array_namespace(v)
    c, s = xp.cos(yaw), xp.sin(yaw)
    return _stack(xp, [c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]])


def pelvis_tilt(quat_wxyz: np.ndarray) -> float:
    """Angle (rad) between the pelvis z axis and world up, from the IMU quaternion (one, numpy)."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=np.float64)
    n = w * w + x * x + y * y + z * z
    cos_tilt = 1.0 - 2.0 * (x * x + y * y) / max(n, 1e-12)
    return float(np.arccos(np.clip(cos_tilt, -1.0, 1.0)))


def wrap_angle(angle: Array) -> Array:
    """Angles wrapped to [-pi, pi)."""
    xp = array_namespace(angle)
    return xp.remainder(angle + np.pi, 2 * np.pi) - np.pi


def unwrap(angle: np.ndarray) -> np.ndarray:
    """Unwrap along axis 0 so consecutive differences never jump by 2*pi."""
    return np.unwrap(np.asarray(angle), axis=0)


def quat_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along time (axis 0) so consecutive quaternions lie in one hemisphere."""
    q = np.array(q, dtype=np.float64, copy=True)
    if len(q) == 0:
        return q
    if q[0, 0] < 0:
        q[0] *= -1
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    # Each negative dot toggles the sign of everything after it.
    flips = np.cumprod(np.where(dots < 0, -1.0, 1.0))
    q[1:] *= flips[:, None]
    return q


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation, batched: q0, q1 (N, 4), t (N,) in [0, 1]."""
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-6
    safe = np.where(small, 1.0, sin_theta)
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w1 = np.where(small, t, np.sin(t * theta) / safe)
    return quat_normalize(w0 * q0 + w1 * q1)


def xyzw_to_wxyz(q: Array) -> Array:
    return q[..., [3, 0, 1, 2]]


def wxyz_to_xyzw(q: Array) -> Array:
    return q[..., [1, 2, 3, 0]]

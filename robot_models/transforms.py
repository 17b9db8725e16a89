"""Rigid transforms as 4x4 homogeneous numpy arrays; quaternions in ROS order [x, y, z, w].

Transforms are named ``T_parent_child``: ``T_world_palm @ p_palm`` gives ``p_world``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.errors import ShapeError


def skew(v: ArrayLike) -> Array:
    """The 3x3 matrix [v]x with [v]x w = v x w."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def quaternion_to_matrix(q: ArrayLike) -> Array:
    """Rotation matrix of the unit quaternion q = [x, y, z, w]; rejects a non-unit quaternion."""
    x, y, z, w = np.asarray(q, dtype=float)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or abs(n - 1.0) > 1e-6:
        raise ShapeError(f"quaternion {list(np.asarray(q, float))} is not a unit quaternion")
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(R: ArrayLike) -> Array:
    """Unit quaternion [x, y, z, w] (w >= 0) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = np.array(
            [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
        )
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.empty(4)
        q[i] = s / 4
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def pose_matrix(position: ArrayLike, quaternion: ArrayLike = (0.0, 0.0, 0.0, 1.0)) -> Array:
    """Homogeneous transform from a position [m] and a quaternion [x, y, z, w]."""
    p = np.asarray(position, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ShapeError(f"position must be 3 finite numbers, got {p.tolist()}")
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(quaternion)
    T[:3, 3] = p
    return T


def inverse(T: ArrayLike) -> Array:
    """Inverse of a rigid transform."""
    T = np.asarray(T, dtype=float)
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


def transform_point(T: ArrayLike, p: ArrayLike) -> Array:
    """T applied to a point (or to an (N, 3) array of points)."""
    T = np.asarray(T, dtype=float)
    p = np.asarray(p, dtype=float)
    return np.asarray(p @ T[:3, :3].T + T[:3, 3])


def rotation_about(axis: ArrayLike, angle: float) -> Array:
    """Rotation matrix about a unit axis by an angle [rad] (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = skew(a)
    return np.asarray(np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K))


def twist_exp(xi: ArrayLike) -> Array:
    """Homogeneous transform exp([v; w]) of a twist, v [m] then w [rad] (SE(3) exponential)."""
    xi = np.asarray(xi, dtype=float)
    v, w = xi[:3], xi[3:]
    th = float(np.linalg.norm(w))
    T = np.eye(4)
    if th < 1e-12:
        T[:3, 3] = v
        return T
    K = skew(w / th)
    T[:3, :3] = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)
    V = np.eye(3) + ((1 - np.cos(th)) / th) * K + ((th - np.sin(th)) / th) * (K @ K)
    T[:3, 3] = V @ v
    return T

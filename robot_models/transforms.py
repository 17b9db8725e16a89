"""Rigid transforms as 4x4 homogeneous numpy arrays; quaternions in ROS order [x, y, z, w].

Transforms are named ``T_parent_child``: ``T_world_palm @ p_palm`` gives ``p_world``. The
maths is Pinocchio's (``pin.Quaternion``, ``pin.SE3``, ``exp3``, ``exp6``, ``skew``); this
module keeps the project's conventions (ROS quaternion order, w >= 0, unit quaternions
refused rather than normalized, numpy arrays in and out).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.errors import ShapeError


def skew(v: ArrayLike) -> Array:
    """The 3x3 matrix [v]x with [v]x w = v x w."""
    return np.asarray(pin.skew(np.asarray(v, dtype=float).reshape(3)))


def quaternion_to_matrix(q: ArrayLike) -> Array:
    """Rotation matrix of the unit quaternion q = [x, y, z, w]; rejects a non-unit quaternion."""
    x, y, z, w = np.asarray(q, dtype=float)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or abs(n - 1.0) > 1e-6:
        raise ShapeError(f"quaternion {list(np.asarray(q, float))} is not a unit quaternion")
    return np.asarray(pin.Quaternion(w, x, y, z).toRotationMatrix())


def matrix_to_quaternion(R: ArrayLike) -> Array:
    """Unit quaternion [x, y, z, w] (w >= 0) of a rotation matrix (Eigen's Shepperd method)."""
    R = np.ascontiguousarray(np.asarray(R, dtype=float)[:3, :3])
    q = np.array(pin.Quaternion(R).coeffs(), dtype=float)  # [x, y, z, w]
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
    return np.asarray(pin.SE3(np.asarray(T, dtype=float)).inverse().homogeneous)


def transform_point(T: ArrayLike, p: ArrayLike) -> Array:
    """T applied to a point (or to an (N, 3) array of points)."""
    T = np.asarray(T, dtype=float)
    p = np.asarray(p, dtype=float)
    return np.asarray(p @ T[:3, :3].T + T[:3, 3])


def rotation_about(axis: ArrayLike, angle: float) -> Array:
    """Rotation matrix about a unit axis by an angle [rad] (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    return np.asarray(pin.exp3(a / np.linalg.norm(a) * float(angle)))


def twist_exp(xi: ArrayLike) -> Array:
    """Homogeneous transform exp([v; w]) of a twist, v [m] then w [rad] (SE(3) exponential)."""
    xi = np.asarray(xi, dtype=float)
    return np.asarray(pin.exp6(pin.Motion(xi[:3], xi[3:])).homogeneous)

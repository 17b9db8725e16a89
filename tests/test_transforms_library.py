"""robot_models.transforms on Pinocchio (pin.Quaternion, pin.SE3, exp3/exp6, skew): the same
numbers, to 1e-12, as the hand-written formulas it replaced (kept here as the reference),
on random and on branch-edge inputs (trace < 0, half turns, tiny twists)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from robot_models import transforms as t
from robot_models.errors import ShapeError
from solvers.subproblems.ik import rotation_vector


def skew_ref(v):
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def quaternion_to_matrix_ref(q):
    x, y, z, w = np.asarray(q, dtype=float)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion_ref(R):
    """Shepperd's method, w >= 0."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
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


def inverse_ref(T):
    T = np.asarray(T, dtype=float)
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


def rotation_about_ref(axis, angle):
    a = np.asarray(axis, dtype=float)
    K = skew_ref(a / np.linalg.norm(a))
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def twist_exp_ref(xi):
    xi = np.asarray(xi, dtype=float)
    v, w = xi[:3], xi[3:]
    th = float(np.linalg.norm(w))
    T = np.eye(4)
    if th < 1e-12:
        T[:3, 3] = v
        return T
    K = skew_ref(w / th)
    T[:3, :3] = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)
    V = np.eye(3) + ((1 - np.cos(th)) / th) * K + ((th - np.sin(th)) / th) * (K @ K)
    T[:3, 3] = V @ v
    return T


def unit_quaternions(n: int) -> np.ndarray:
    q = np.random.default_rng(17).normal(size=(n, 4))
    edge = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0.6, 0, 0.8, 0]]
    return np.vstack([q / np.linalg.norm(q, axis=1, keepdims=True), edge])


@pytest.mark.parametrize("q", unit_quaternions(200))
def test_quaternions_and_matrices_match_the_formulas(q) -> None:
    R = t.quaternion_to_matrix(q)
    np.testing.assert_allclose(R, quaternion_to_matrix_ref(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        t.matrix_to_quaternion(R), matrix_to_quaternion_ref(R), rtol=0, atol=1e-12
    )
    T = t.pose_matrix([0.3, -1.2, 2.5], q)
    np.testing.assert_allclose(t.inverse(T), inverse_ref(T), rtol=0, atol=1e-12)


def twist_matrix(xi) -> np.ndarray:
    X = np.zeros((4, 4))
    X[:3, :3] = skew_ref(xi[3:])
    X[:3, 3] = xi[:3]
    return X


def test_twists_rotations_and_skew_match_the_formulas() -> None:
    """exp of a twist is the matrix exponential of its 4x4 form (scipy's expm) at every
    size, and the old closed form where that form is well conditioned: for rotations of
    1e-12 to 1e-3 rad its (1 - cos t) / t loses up to ~1e-9 to cancellation, which
    Pinocchio's Taylor branch does not."""
    rng = np.random.default_rng(3)
    for scale in (0.0, 1e-13, 1e-7, 1e-3, 1.0, 3.0):
        for _ in range(50):
            xi = rng.normal(size=6) * np.array([1, 1, 1, scale, scale, scale])
            T = t.twist_exp(xi)
            np.testing.assert_allclose(T, expm(twist_matrix(xi)), rtol=0, atol=1e-12)
            if scale == 0 or scale <= 1e-13 or scale >= 1e-3:
                np.testing.assert_allclose(T, twist_exp_ref(xi), rtol=0, atol=1e-12)
    for _ in range(200):
        axis, angle = rng.normal(size=3), rng.uniform(-2 * np.pi, 2 * np.pi)
        np.testing.assert_allclose(
            t.rotation_about(axis, angle), rotation_about_ref(axis, angle), rtol=0, atol=1e-12
        )
        np.testing.assert_array_equal(t.skew(axis), skew_ref(axis))


def test_a_non_unit_quaternion_is_still_refused() -> None:
    with pytest.raises(ShapeError):
        t.quaternion_to_matrix([0, 0, 0, 1.1])
    with pytest.raises(ShapeError):
        t.quaternion_to_matrix([0, 0, np.nan, 1])


def test_the_ik_rotation_error_is_the_log_map() -> None:
    """rotation_vector(exp(w)) = w for angles from 1e-10 rad to pi - 1e-9 (known values; the
    old arccos formula was off by 1e-7 at pi - 1e-5 and flipped the axis at pi - 1e-7)."""
    rng = np.random.default_rng(5)
    for angle in (1e-10, 1e-5, 0.5, 2.0, np.pi - 1e-5, np.pi - 1e-7, np.pi - 1e-9):
        for _ in range(20):
            axis = rng.normal(size=3)
            w = axis / np.linalg.norm(axis) * angle
            R = t.rotation_about(w, angle)
            np.testing.assert_allclose(rotation_vector(R), w, rtol=0, atol=1e-12)

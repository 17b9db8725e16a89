"""Point contact with friction: wrench matrix, basis, cones, derivative wrenches."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.contact import PointContact, wrench_of
from robot_models.errors import ShapeError
from robot_models.surfaces import Cylinder, Ellipsoid, RoundedBox, Sphere
from tests.helpers import numerical_jacobian

L = 0.0508


def _contact(shape, x, mu=0.5) -> PointContact:
    return PointContact(shape.project(np.asarray(x, float)), mu, L)


def test_wrench_matrix_is_force_and_moment_about_the_centre() -> None:
    """G f = [F; p x F / L] with F = -f_n n + f_1 t1 + f_2 t2, computed directly."""
    c = _contact(Cylinder(), [0.03, 0.07, 0.02])
    sp = c.point
    f = np.array([2.0, 0.3, -0.4])
    F = -f[0] * sp.normal + f[1] * sp.t1 + f[2] * sp.t2
    expected = np.concatenate([F, np.cross(sp.position, F) / L])
    np.testing.assert_allclose(c.wrench_matrix @ f, expected)
    np.testing.assert_allclose(c.wrench_matrix @ f, wrench_of(F, sp.position, L))


def test_unit_wrenches_are_normal_plus_friction_scaled_tangents() -> None:
    c = _contact(Sphere(0.04), [0.0, 0.0, 0.1], mu=0.3)
    sp = c.point
    W = c.unit_wrenches
    np.testing.assert_allclose(W[:3, 0], -sp.normal)
    np.testing.assert_allclose(W[:3, 1], 0.3 * sp.t1)
    np.testing.assert_allclose(W[:3, 2], 0.3 * sp.t2)


def test_normal_force_on_a_sphere_has_no_moment() -> None:
    """On a sphere about its centre the normal force passes through the centre."""
    c = _contact(Sphere(0.04), [0.01, 0.02, -0.03])
    np.testing.assert_allclose(c.wrench_matrix[3:, 0], 0.0, atol=1e-15)


@pytest.mark.parametrize("mu,rank", [(0.5, 3), (0.0, 1)])
def test_wrench_basis_is_orthonormal_and_spans_the_contact(mu: float, rank: int) -> None:
    c = _contact(RoundedBox([0.05, 0.03, 0.02], 0.005), [0.02, 0.01, 0.1], mu)
    wb = c.wrench_basis()
    assert wb.basis.shape == (6, rank)
    np.testing.assert_allclose(wb.basis.T @ wb.basis, np.eye(rank), atol=1e-12)
    W = c.unit_wrenches
    np.testing.assert_allclose(wb.basis @ (wb.basis.T @ W), W, atol=1e-12)  # spans them
    np.testing.assert_allclose(
        np.sort(wb.magnitudes)[::-1], np.linalg.svd(W, compute_uv=False)[:rank], atol=1e-12
    )


def test_pyramid_edges_lie_on_the_cone_and_faces_are_inscribed() -> None:
    c = _contact(Cylinder(), [0.1, 0.0, 0.0], mu=0.4)
    E = c.cone_edges(8)
    assert all(c.in_cone(e) for e in E.T)
    np.testing.assert_allclose(np.hypot(E[1], E[2]), 0.4 * E[0])
    A = c.pyramid_inequalities(8)
    assert np.all(A @ E <= 1e-12)  # every edge satisfies every face
    rng = np.random.default_rng(0)
    for _ in range(200):  # inside the pyramid => inside the exact cone
        f = np.concatenate([[1.0], rng.uniform(-0.4, 0.4, 2)])
        if np.all(A @ f <= 0):
            assert c.in_cone(f)
    np.testing.assert_allclose(c.edge_wrenches(8), c.wrench_matrix @ E)
    with pytest.raises(ShapeError):
        c.cone_edges(2)


def _smooth(shape, seed, n):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        sp = shape.project(rng.normal(size=3) * shape.bounding_radius)
        if abs(abs(sp.normal[2]) - np.cos(np.pi / 6)) < 0.05:
            continue
        if isinstance(shape, Cylinder) and sp.patch != "side":
            continue
        if isinstance(shape, Cylinder) and abs(abs(sp.position[2]) - shape.height / 2) < 2e-3:
            continue
        out.append(sp)
    return out


@pytest.mark.parametrize(
    "shape",
    [Sphere(0.04), Cylinder(), Ellipsoid([0.05, 0.03, 0.02])],
    ids=["sphere", "cylinder", "ellipsoid"],
)
def test_derivative_wrenches_match_finite_differences(shape) -> None:
    """dG/ds_k (walk along t_k and project) and dG/du, dG/dv (walk in coordinates)."""
    for sp in _smooth(shape, 1, 15):
        c = PointContact(sp, 0.5, L)
        dG = c.derivative_wrench_matrices()
        for k, t in enumerate((sp.t1, sp.t2)):

            def G_along(s: np.ndarray, t: np.ndarray = t, sp=sp) -> np.ndarray:
                return PointContact(shape.project(sp.position + s[0] * t), 0.5, L).wrench_matrix

            np.testing.assert_allclose(
                numerical_jacobian(G_along, np.zeros(1))[..., 0], dG[k], atol=1e-5
            )
        dGuv = c.derivative_wrenches_uv()

        def G_uv(uv: np.ndarray, sp=sp) -> np.ndarray:
            return PointContact(shape.point_at(*uv), 0.5, L).wrench_matrix

        num = numerical_jacobian(G_uv, np.array(sp.uv), eps=1e-7)
        np.testing.assert_allclose(np.moveaxis(num, -1, 0), dGuv, atol=1e-6)


def test_box_derivative_wrenches_match_finite_differences() -> None:
    box = RoundedBox([0.05, 0.03, 0.02], 0.01)
    for x in ([0.0, 0.0, 0.1], [0.1, 0.1, 0.0], [0.1, 0.1, 0.1]):  # face, edge, corner
        sp = box.project(np.array(x))
        c = PointContact(sp, 0.5, L)
        dG = c.derivative_wrench_matrices()
        for k, t in enumerate((sp.t1, sp.t2)):

            def G_along(s: np.ndarray, t: np.ndarray = t, sp=sp) -> np.ndarray:
                return PointContact(box.project(sp.position + s[0] * t), 0.5, L).wrench_matrix

            np.testing.assert_allclose(
                numerical_jacobian(G_along, np.zeros(1))[..., 0], dG[k], atol=1e-5
            )


@pytest.mark.parametrize("mu,L_", [(-0.1, L), (float("nan"), L), (0.5, 0.0), (0.5, -1.0)])
def test_bad_contact_parameters_are_typed_errors(mu: float, L_: float) -> None:
    with pytest.raises(ShapeError):
        PointContact(Sphere(0.04).project([1.0, 0, 0]), mu, L_)

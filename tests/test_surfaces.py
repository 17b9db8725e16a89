"""Analytic surfaces: projection, normals, tangent frames, every derivative vs finite
differences."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robot_models.errors import ShapeError
from robot_models.surfaces import Cylinder, Ellipsoid, RoundedBox, Sphere, Surface
from robot_models.transforms import pose_matrix
from tests.helpers import numerical_jacobian

SHAPES: dict[str, Surface] = {
    "sphere": Sphere(0.04),
    "cylinder": Cylinder(),
    "ellipsoid": Ellipsoid([0.05, 0.03, 0.02]),
    "box": RoundedBox([0.05, 0.03, 0.02], 0.008),
}


@pytest.fixture(params=list(SHAPES))
def shape(request: pytest.FixtureRequest) -> Surface:
    return SHAPES[request.param]


def _probe_points(shape: Surface, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)) * shape.bounding_radius


def test_default_cylinder_is_the_papers() -> None:
    """4 in diameter: radius 0.0508 m."""
    assert Cylinder().radius == pytest.approx(0.0508)


def test_projection_lies_on_the_surface_and_is_idempotent(shape: Surface) -> None:
    for x in _probe_points(shape, 100, 0):
        sp = shape.project(x)
        assert abs(shape.signed_distance(sp.position)) < 1e-12
        np.testing.assert_allclose(shape.project(sp.position).position, sp.position, atol=1e-12)


def test_projection_is_the_closest_point(shape: Surface) -> None:
    """No surface point (from a dense independent sample) is closer than the projection."""
    cloud = np.array([shape.project(y).position for y in _probe_points(shape, 3000, 1)])
    for x in _probe_points(shape, 40, 2):
        d = np.linalg.norm(x - shape.project(x).position)
        assert d <= np.min(np.linalg.norm(cloud - x, axis=1)) + 1e-12


def test_offset_along_the_normal_projects_back(shape: Surface) -> None:
    """p + s n projects to p for small s of either sign (n is the outward normal)."""
    for x in _probe_points(shape, 50, 3):
        sp = shape.project(x)
        near_rim = (
            abs(abs(sp.position[2]) - 0.1) < 2e-3
            and np.hypot(*sp.position[:2]) > Cylinder().radius - 2e-3
        )
        if shape.kind == "cylinder" and near_rim:
            continue  # at the sharp rim an inward offset can cross to the other face
        for s in (1e-3, -1e-3):
            np.testing.assert_allclose(
                shape.project(sp.position + s * sp.normal).position, sp.position, atol=1e-10
            )
        assert shape.signed_distance(sp.position + 1e-3 * sp.normal) == pytest.approx(1e-3)
        assert shape.signed_distance(sp.position - 1e-3 * sp.normal) == pytest.approx(-1e-3)


def test_tangent_frame_is_orthonormal_and_right_handed(shape: Surface) -> None:
    for x in _probe_points(shape, 50, 4):
        F = shape.project(x).frame
        np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
        assert np.linalg.det(F) == pytest.approx(1.0)


def _smooth_points(shape: Surface, n: int, seed: int):
    """Surface points away from the rim, the pole switch and patch boundaries."""
    out = []
    for x in _probe_points(shape, 5 * n, seed):
        sp = shape.project(x)
        if abs(abs(sp.normal[2]) - np.cos(np.pi / 6)) < 0.05:
            continue
        if isinstance(shape, Cylinder):
            rho = np.hypot(*sp.position[:2])
            if (
                abs(abs(sp.position[2]) - shape.height / 2) < 2e-3
                or (sp.patch != "side" and rho > shape.radius - 2e-3)
                or rho < 2e-3
            ):
                continue
        if isinstance(shape, RoundedBox):
            c = shape.half_extents - shape.edge_radius
            if np.any(np.abs(np.abs(sp.position) - c) < 2e-3):
                continue
        out.append(sp)
        if len(out) == n:
            break
    return out


def test_rates_along_tangents_match_finite_differences(shape: Surface) -> None:
    """Walking along t_k (then projecting): dp/ds = t_k, dn/ds, dt1/ds, dt2/ds as reported."""
    for sp in _smooth_points(shape, 25, 5):
        for k, t in enumerate((sp.t1, sp.t2)):

            def walk(s: np.ndarray, t: np.ndarray = t, sp=sp) -> np.ndarray:
                q = shape.project(sp.position + s[0] * t)
                return np.concatenate([q.position, q.normal, q.t1, q.t2])

            d = numerical_jacobian(walk, np.zeros(1), eps=1e-6)[:, 0]
            np.testing.assert_allclose(d[:3], t, atol=1e-6)
            np.testing.assert_allclose(d[3:6], sp.dn_ds[k], atol=2e-5)
            np.testing.assert_allclose(d[6:9], sp.dt1_ds[k], atol=2e-5)
            np.testing.assert_allclose(d[9:], sp.dt2_ds[k], atol=2e-5)


@pytest.mark.parametrize("name", ["sphere", "cylinder", "ellipsoid"])
def test_rates_along_uv_match_finite_differences(name: str) -> None:
    """dp/du, dp/dv, dn/du, dn/dv against central differences of point_at."""
    shape = SHAPES[name]
    for sp in _smooth_points(shape, 25, 6):
        assert sp.uv is not None and sp.dp_duv is not None and sp.dn_duv is not None

        def at(uv: np.ndarray) -> np.ndarray:
            q = shape.point_at(*uv)
            return np.concatenate([q.position, q.normal])

        d = numerical_jacobian(at, np.array(sp.uv), eps=1e-7)
        np.testing.assert_allclose(d[:3].T, sp.dp_duv, atol=1e-7)
        np.testing.assert_allclose(d[3:].T, sp.dn_duv, atol=1e-6)
        # The coordinates of a projected point give the point back.
        np.testing.assert_allclose(shape.point_at(*sp.uv).position, sp.position, atol=1e-12)


@pytest.mark.parametrize("name", ["sphere", "cylinder", "ellipsoid"])
def test_uv_parameterization_is_outward_oriented(name: str) -> None:
    """dp/du x dp/dv points along the outward normal."""
    for sp in _smooth_points(SHAPES[name], 20, 7):
        assert sp.dp_duv is not None
        c = np.cross(sp.dp_duv[0], sp.dp_duv[1])
        assert c @ sp.normal > 0


def test_sphere_and_cylinder_closed_forms() -> None:
    s = Sphere(0.04).project([0.1, 0.0, 0.0])
    np.testing.assert_allclose(s.position, [0.04, 0, 0])
    np.testing.assert_allclose(s.shape_operator, np.diag([0, 1, 1]) / 0.04, atol=1e-15)
    c = Cylinder(0.05, 0.2).project([0.0, 0.1, 0.03])
    np.testing.assert_allclose(c.position, [0, 0.05, 0.03], atol=1e-15)
    assert c.patch == "side"
    np.testing.assert_allclose(c.t2, [0, 0, 1])  # axial
    assert c.uv == pytest.approx((np.pi / 2, 0.03))
    top = Cylinder(0.05, 0.2).project([0.01, 0.0, 0.3])
    assert top.patch == "top" and top.uv == pytest.approx((0.0, 0.1 + 0.04))


def test_ellipsoid_reduces_to_sphere() -> None:
    e, s = Ellipsoid([0.03, 0.03, 0.03]), Sphere(0.03)
    for x in _probe_points(s, 30, 8):
        a, b = e.project(x), s.project(x)
        np.testing.assert_allclose(a.position, b.position, atol=1e-12)
        np.testing.assert_allclose(a.shape_operator, b.shape_operator, atol=1e-9)


def test_batched_signed_distances_match_the_point_by_point_ones(shape: Surface) -> None:
    """Every shape's ``signed_distances`` (the ellipsoid's: Newton on all points at once)
    against ``signed_distance`` point by point (the ellipsoid's: brentq), for points inside,
    outside, far off, at the centre and on the axes."""
    r = shape.bounding_radius
    X = np.vstack(
        [
            _probe_points(shape, 300, 7),
            _probe_points(shape, 20, 8) * 1e-3,
            _probe_points(shape, 10, 9) * 100.0,
            np.zeros((1, 3)),
            0.5 * r * np.eye(3),
            -2.0 * r * np.eye(3),
            [[0.0, 0.0, 1e-14]],
        ]
    )
    one = np.array([shape.signed_distance(x) for x in X])
    many = shape.signed_distances(X)
    assert many.shape == (len(X),)
    assert many == pytest.approx(one, rel=1e-12, abs=1e-14)


def test_ellipsoid_distances_reduce_to_the_sphere_closed_form() -> None:
    rng = np.random.default_rng(3)
    X = rng.normal(size=(200, 3)) * 0.05
    d = Ellipsoid([0.04, 0.04, 0.04]).signed_distances(X)
    assert d == pytest.approx(np.linalg.norm(X, axis=1) - 0.04, abs=1e-15)


def test_box_faces_edges_corners() -> None:
    b = RoundedBox([0.05, 0.03, 0.02], 0.008)
    face = b.project([0.0, 0.0, 0.1])
    assert face.patch == "face" and np.allclose(face.position, [0, 0, 0.02])
    assert np.allclose(face.shape_operator, 0)
    corner = b.project([1.0, 1.0, 1.0])
    assert corner.patch == "corner"
    np.testing.assert_allclose(
        np.linalg.eigvalsh(corner.shape_operator), [0, 1 / 0.008, 1 / 0.008], atol=1e-9
    )


def test_world_pose_round_trip() -> None:
    T = pose_matrix([0.5, 0.0, 0.3], [0.0, np.sin(0.4), 0.0, np.cos(0.4)])
    cyl = Cylinder(pose=T)
    xw = np.array([0.6, 0.1, 0.35])
    sp = cyl.project_world(xw)
    np.testing.assert_allclose(cyl.to_world(cyl.to_object(xw)), xw, atol=1e-15)
    # Distance is frame-independent.
    assert np.linalg.norm(cyl.to_world(sp.position) - xw) == pytest.approx(
        np.linalg.norm(Cylinder().project(cyl.to_object(xw)).position - cyl.to_object(xw))
    )


@pytest.mark.parametrize(
    "make",
    [
        lambda: Sphere(0),
        lambda: Sphere(-1),
        lambda: Cylinder(0.05, 0),
        lambda: Ellipsoid([0.1, 0.0, 0.1]),
        lambda: Ellipsoid([1, 2]),
        lambda: RoundedBox([0.1, 0.1, 0.1], 0.2),
        lambda: RoundedBox([0.1, 0.1, 0.1], 0.0),
        lambda: Sphere(float("nan")),
        lambda: Sphere(0.1, pose=np.diag([1.0, 1.0, -1.0, 1.0])),
    ],
)
def test_bad_shapes_are_typed_errors(make) -> None:
    with pytest.raises(ShapeError):
        make()


def _same_point(a, b) -> bool:
    """Two surface points equal field by field, to the last bit."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if x is None or y is None or not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


def test_a_projection_is_the_projected_point_bit_for_bit(shape: Surface) -> None:
    """``projection(x)``: its normal at once and its point when asked are ``project(x)``'s,
    every field to the last bit, for points inside, outside, near the surface and on every
    patch (the closing search compares the touches' normals and keeps the chosen points)."""
    X = np.vstack([_probe_points(shape, 200, 3), _probe_points(shape, 50, 4) * 0.2])
    for x in X:
        pr, want = shape.projection(x), shape.project(x)
        assert np.array_equal(pr.normal, want.normal)
        assert _same_point(pr.point, want) and pr.point is pr.point  # made once


def test_bad_points_are_typed_errors() -> None:
    with pytest.raises(ShapeError):
        Sphere(0.1).project([np.nan, 0, 0])
    with pytest.raises(ShapeError):
        Sphere(0.1).project([0, 0])
    with pytest.raises(ShapeError):
        Cylinder().projection([np.inf, 0, 0])
    with pytest.raises(ShapeError):
        RoundedBox([0.1, 0.1, 0.1], 0.01).point_at(0.0, 0.0)


def test_flat_around_is_the_sphere_s_closed_form() -> None:
    """Probes 4 mm out along the tangent plane and 1 mm below it lie inside a sphere of
    radius R exactly when 16 + 1 < 2 R (in mm): a sphere sharper than 8.5 mm is a bump."""
    for R, flat in ((0.0084, False), (0.0086, True), (0.04, True)):
        s = Sphere(R)
        for direction in ([0, 0, 1.0], [1.0, -2.0, 0.5]):
            site = s.project(np.asarray(direction) * R * 3)
            assert s.flat_around(site, 0.004, 0.001) is flat, (R, direction)


def test_flat_around_tells_a_face_from_its_edges() -> None:
    """On a box with 0.5 mm rounded edges, a site more than 4 mm from a side face is flat
    (1 mm below the top, where the probes lie, the side is flat), a nearer one is on an
    edge; on a cylinder, the side near a cap's rim and the cap near the rim are on an edge,
    the middle of either is flat."""
    box = RoundedBox([0.05, 0.03, 0.02], 0.0005)
    for x, flat in ((0.0, True), (0.0455, True), (0.0465, False), (0.049, False)):
        site = box.project([x, 0.0, 0.1])  # the +z face, x from its centre to its edge
        assert box.flat_around(site, 0.004, 0.001) is flat, x
    cyl = Cylinder(0.03, 0.2)  # caps at z = +-0.1
    for point, flat in (
        ([0.1, 0.0, 0.0], True),  # the side's middle
        ([0.1, 0.0, 0.098], False),  # the side, 2 mm from the rim
        ([0.0, 0.0, 0.2], True),  # a cap's centre
        ([0.028, 0.0, 0.2], False),  # a cap, 2 mm from the rim
    ):
        assert cyl.flat_around(cyl.project(point), 0.004, 0.001) is flat, point

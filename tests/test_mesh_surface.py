"""The mesh surface (robot_models.surfaces.mesh): its Phong normal field and rates against
finite differences, and finely tessellated spheres and cylinders against the analytic
surfaces within the tessellation error."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from robot_models.errors import ShapeError
from robot_models.surfaces import Cylinder, Sphere
from robot_models.surfaces.base import tangent_frame
from robot_models.surfaces.mesh import MeshSurface
from robot_models.surfaces.mesh_normals import tangent_rates
from tests.helpers import touches_first_where_distances_say

R = 0.05  # [m]


def cylinder_mesh(radius: float, height: float, sections: int, rings: int) -> MeshSurface:
    """A capped cylinder about z: ``rings`` bands of ``sections`` quads, fanned caps."""
    theta = 2 * np.pi * np.arange(sections) / sections
    z = np.linspace(-height / 2, height / 2, rings + 1)
    ring = np.column_stack([radius * np.cos(theta), radius * np.sin(theta)])
    V = [np.column_stack([ring, np.full(sections, zk)]) for zk in z]
    V.append(np.array([[0.0, 0.0, -height / 2], [0.0, 0.0, height / 2]]))
    V = np.vstack(V)
    bottom, top = len(V) - 2, len(V) - 1
    F = []
    for k in range(rings):
        for i in range(sections):
            a, b = k * sections + i, k * sections + (i + 1) % sections
            F += [[a, b, b + sections], [a, b + sections, a + sections]]
    for i in range(sections):
        F.append([bottom, (i + 1) % sections, i])
        j = rings * sections
        F.append([top, j + i, j + (i + 1) % sections])
    return MeshSurface(V, np.array(F))


@pytest.fixture(scope="module")
def sphere_mesh() -> MeshSurface:
    m = trimesh.creation.icosphere(subdivisions=5, radius=R)  # 20480 faces
    return MeshSurface(m.vertices, m.faces)


@pytest.fixture(scope="module")
def bumpy_mesh() -> MeshSurface:
    """A non-convex closed surface: a sphere with radial bumps (saddles, both curvatures)."""
    m = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    V = np.asarray(m.vertices)
    r = R * (1 + 0.2 * np.sin(3 * V[:, 0]) * np.cos(2 * V[:, 1] + V[:, 2]))
    return MeshSurface(V * r[:, None], m.faces)


def interior_points(surface: MeshSurface, count: int, seed: int) -> list[tuple[np.ndarray, int]]:
    """Points well inside random faces (barycentrics >= 0.2), with their face."""
    rng = np.random.default_rng(seed)
    out = []
    for f in rng.choice(len(surface.faces), count, replace=False):
        b = rng.dirichlet([4, 4, 4])
        b = 0.2 + 0.4 * b  # each in [0.2, 0.6], sum 1
        out.append((b @ surface.vertices[surface.faces[f]], int(f)))
    return out


def test_tangent_rates_equal_the_base_convention() -> None:
    """For a symmetric shape operator the fast frame equals surfaces.base.tangent_frame."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        P = np.eye(3) - np.outer(n, n)
        A = rng.normal(size=(3, 3))
        S = P @ (A + A.T) @ P
        for a, b in zip(tangent_rates(n, S), tangent_frame(n, S), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)


@pytest.mark.parametrize("which", ["sphere_mesh", "bumpy_mesh"])
def test_rates_match_finite_differences(which: str, request: pytest.FixtureRequest) -> None:
    """Moving along t_k and re-projecting: the normal and the tangent frame change by
    dn_ds[k], dt1_ds[k], dt2_ds[k], the point by t_k's part in the face plane."""
    s: MeshSurface = request.getfixturevalue(which)
    h = 1e-7
    for p, f in interior_points(s, 12, seed=1):
        sp = s.project(p + 1e-4 * s.face_normals[f])
        assert sp.patch == f"face {f}"
        np.testing.assert_allclose(sp.position, p, atol=1e-12)
        nf = s.face_normals[f]
        for k, t in enumerate((sp.t1, sp.t2)):
            q = s.project(sp.position + h * t)
            np.testing.assert_allclose((q.position - sp.position) / h, t - nf * (nf @ t), atol=1e-6)
            scale = 1 + np.abs(sp.dn_ds).max()
            np.testing.assert_allclose((q.normal - sp.normal) / h, sp.dn_ds[k], atol=1e-5 * scale)
            np.testing.assert_allclose((q.t1 - sp.t1) / h, sp.dt1_ds[k], atol=1e-5 * scale)
            np.testing.assert_allclose((q.t2 - sp.t2) / h, sp.dt2_ds[k], atol=1e-5 * scale)
        S = sp.shape_operator
        np.testing.assert_allclose(S, S.T, atol=1e-12)
        np.testing.assert_allclose(S @ sp.normal, 0, atol=1e-9)


def test_normal_field_is_continuous_across_edges(bumpy_mesh: MeshSurface) -> None:
    """Phong normals agree on both sides of a shared edge (no facet jumps)."""
    s = bumpy_mesh
    F = s.faces
    f0 = 100
    for k in range(3):
        a, b = F[f0, k], F[f0, (k + 1) % 3]
        other = next(g for g in np.nonzero(np.isin(F, [a, b]).sum(axis=1) == 2)[0] if g != f0)
        mid = 0.5 * (s.vertices[a] + s.vertices[b])
        n0, _ = s.smooth_normal(mid, f0)
        n1, _ = s.smooth_normal(mid, int(other))
        np.testing.assert_allclose(n0, n1, atol=1e-12)
        assert np.linalg.norm(s.face_normals[f0] - s.face_normals[other]) > 1e-3


def test_fine_sphere_matches_the_analytic_sphere(sphere_mesh: MeshSurface) -> None:
    """Projection, normal, shape operator and signed distance of a 20480-face icosphere
    equal the sphere's within its tessellation error (edge ~2.4 mm on r = 50 mm)."""
    s, a = sphere_mesh, Sphere(R)
    V, F = s.vertices, s.faces
    edge = float(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1).max())
    sag = edge**2 / (8 * R)  # a chord's distance from the circle
    rng = np.random.default_rng(2)
    dirs = rng.normal(size=(60, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for d, r in zip(dirs, rng.uniform(0.5 * R, 2 * R, len(dirs)), strict=True):
        x = r * d
        sm, sa = s.project(x), a.project(x)
        # the sag, plus the facet's tilt (< edge / R) over the distance from the surface
        assert np.linalg.norm(sm.position - sa.position) < 2 * sag + abs(r - R) * edge / R
        p = sm.position
        assert R - 2 * sag < np.linalg.norm(p) <= R + 1e-12  # on a chord
        # the normal field at the mesh's point: the sphere's there, to second order
        assert np.linalg.norm(sm.normal - p / np.linalg.norm(p)) < (edge / R) ** 2
        assert (
            np.linalg.norm(sm.normal - sa.normal)
            < np.linalg.norm(p - sa.position) / R + (edge / R) ** 2
        )
        # curvature 1/R within the normal's variation over one face
        assert np.abs(sm.shape_operator - sa.shape_operator).max() < 0.1 / R
        assert abs(s.signed_distance(x) - a.signed_distance(x)) < 2 * sag + 1e-9
        assert s.inside(x) == a.inside(x)


def test_fine_cylinder_matches_the_analytic_cylinder() -> None:
    """On a 256 x 40 tessellated cylinder (away from the rims, where Phong blends the
    crease within one ring of faces) the normal and the curvature equal the cylinder's."""
    radius, height = 0.0508, 0.2
    s, a = cylinder_mesh(radius, height, 256, 40), Cylinder(radius, height)
    edge = 2 * np.pi * radius / 256
    rng = np.random.default_rng(4)
    for _ in range(40):
        phi, z = rng.uniform(0, 2 * np.pi), rng.uniform(-0.4 * height, 0.4 * height)
        x = np.array([1.3 * radius * np.cos(phi), 1.3 * radius * np.sin(phi), z])
        sm, sa = s.project(x), a.project(x)
        p = sm.position
        assert radius - edge**2 / (4 * radius) < np.hypot(p[0], p[1]) <= radius + 1e-12
        radial = np.array([p[0], p[1], 0.0]) / np.hypot(p[0], p[1])
        assert np.linalg.norm(sm.normal - radial) < (edge / radius) ** 2
        assert np.linalg.norm(sm.position - sa.position) < 0.3 * radius * edge / radius
        np.testing.assert_allclose(sm.shape_operator, sa.shape_operator, atol=0.02 / radius)
        assert abs(sm.dn_ds[0] @ sm.t1) == pytest.approx(1 / radius, rel=0.02)  # t1 around
        assert np.linalg.norm(sm.dn_ds[1]) < 0.02 / radius  # t2 along the axis: straight
    cap = s.project(np.array([0.01, 0.0, 0.15]))
    np.testing.assert_allclose(cap.normal, [0, 0, 1], atol=1e-9)  # flat inside the cap
    np.testing.assert_allclose(cap.dn_ds, 0, atol=1e-9)


def test_winding_number_counts_overlapping_bodies() -> None:
    """Two overlapping closed boxes: 2 in the overlap, 1 in one only, 0 outside."""
    a = trimesh.creation.box([0.04, 0.04, 0.04])
    b = trimesh.creation.box([0.04, 0.04, 0.04])
    b.apply_translation([0.02, 0, 0])
    m = trimesh.util.concatenate([a, b])
    s = MeshSurface(m.vertices, m.faces)
    assert s.winding_number([0.01, 0, 0]) == pytest.approx(2.0)
    assert s.winding_number([-0.015, 0, 0]) == pytest.approx(1.0)
    assert s.winding_number([0.1, 0, 0]) == pytest.approx(0.0, abs=1e-12)
    # inside a, nearest to b's face (outside b): still inside
    assert s.signed_distance([0.0005 - 0.0, 0.0, 0.0]) < 0
    assert s.signed_distance([0.05, 0.0, 0.0]) == pytest.approx(0.01)


def test_posed_copy_shares_the_bvh_and_moves_the_frame(sphere_mesh: MeshSurface) -> None:
    """A posed view answers in its own world frame, with the same object-frame geometry."""
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.1, 0.3]
    moved = sphere_mesh.posed(T)
    assert moved.bvh is sphere_mesh.bvh
    x = np.array([0.5, 0.1, 0.3 + 2 * R])
    sp = moved.project_world(x)
    np.testing.assert_allclose(sp.normal, [0, 0, 1], atol=0.01)
    np.testing.assert_allclose(moved.to_world(sp.position), [0.5, 0.1, 0.3 + R], atol=1e-3)


def test_bad_meshes_are_refused() -> None:
    """Too few faces, out-of-range indices, non-finite vertices: a ShapeError each."""
    V = np.eye(3)
    with pytest.raises(ShapeError, match="triangles"):
        MeshSurface(V, [[0, 1, 2]])
    with pytest.raises(ShapeError, match="does not exist"):
        MeshSurface(np.vstack([V, [0, 0, 0]]), [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 9]])
    with pytest.raises(ShapeError, match="finite"):
        MeshSurface(np.full((4, 3), np.nan), [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])
    with pytest.raises(ShapeError, match="3 finite numbers"):
        trimesh_box = trimesh.creation.box([0.1, 0.1, 0.1])
        MeshSurface(trimesh_box.vertices, trimesh_box.faces).project([0, np.inf, 0])


def _paths(radius: float, seed: int) -> list[np.ndarray]:
    """Straight and bent paths of 41 points (a closing sweep's length) about a body of
    ``radius``: from far off towards it and through it, from inside it out, grazing past it,
    with fine and coarse steps."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(40):
        a = rng.normal(size=3)
        a *= rng.uniform(1.2, 4.0) * radius / np.linalg.norm(a)
        b = rng.normal(size=3) * rng.uniform(0.0, 1.5) * radius
        bend = rng.normal(size=3) * rng.uniform(0.0, 0.5) * radius
        t = np.linspace(0.0, 1.0, 41)[:, None]
        path = (1 - t) * a + t * b + 4 * t * (1 - t) * bend
        out += [path, path[::-1]]  # the reverse: from inside (or nearer) out
    return out


@pytest.mark.parametrize("which", ["sphere_mesh", "bumpy_mesh", "two_boxes"])
def test_first_within_equals_the_point_by_point_distances(
    which: str, request: pytest.FixtureRequest
) -> None:
    """The mesh's ``first_within`` (points skipped and signs carried where its distances
    prove them) finds the same first point within reach, at the same signed distance, as
    ``signed_distance`` evaluated at every point of the path; for a convex, a non-convex
    and a two-body mesh (whose signs need the winding number)."""
    if which == "two_boxes":
        a, b = trimesh.creation.box([0.06, 0.06, 0.06]), trimesh.creation.box([0.06] * 3)
        b.apply_translation([0.04, 0.0, 0.0])
        m = trimesh.util.concatenate([a, b])
        surface = MeshSurface(m.vertices, m.faces)
    else:
        surface = request.getfixturevalue(which)
    hits = 0
    for reach in (0.0, 0.006, 0.012):
        for path in _paths(surface.bounding_radius, 11):
            got = surface.first_within(path, reach)
            hits += touches_first_where_distances_say(surface, path, reach, got)
    assert hits > 60  # of 240: many paths reach the body
    paths = np.array(_paths(surface.bounding_radius, 11))
    each = list(surface.first_within_each(paths, 0.006))
    assert each == [surface.first_within(path, 0.006) for path in paths]


@pytest.mark.parametrize("which", ["sphere_mesh", "bumpy_mesh"])
def test_a_projection_is_the_projected_point(which: str, request) -> None:
    """A mesh's ``projection`` is its ``project``: the Phong normal and the point's rates,
    bit for bit."""
    mesh = request.getfixturevalue(which)
    rng = np.random.default_rng(5)
    for x in rng.normal(size=(60, 3)) * mesh.bounding_radius:
        pr, want = mesh.projection(x), mesh.project(x)
        assert np.array_equal(pr.normal, want.normal)
        assert np.array_equal(pr.point.dn_ds, want.dn_ds)
        assert np.array_equal(pr.point.shape_operator, want.shape_operator)


def test_a_mesh_site_is_flat_on_a_face_and_on_a_seam_between_bodies_not_at_an_edge() -> None:
    """A 4 x 4 x 14 cm carton: its face's middle is flat, 1 mm from an edge is not. Two
    bodies touching along a face (as a V-HACD file's pieces do): a site on their common
    plane next to the seam is flat, since the union carries on."""
    carton = trimesh.creation.box([0.04, 0.04, 0.14])
    s = MeshSurface(carton.vertices, carton.faces)
    assert s.flat_around(s.project([0.0, 0.1, 0.0]), 0.004, 0.001)
    assert not s.flat_around(s.project([0.019, 0.1, 0.0]), 0.004, 0.001)
    assert not s.flat_around(s.project([0.0, 0.1, 0.069]), 0.004, 0.001)
    a = trimesh.creation.box([0.04, 0.04, 0.04])
    b = trimesh.creation.box([0.04, 0.04, 0.04])
    b.apply_translation([0.04, 0.0, 0.0])  # touching a along x = 0.02
    m = trimesh.util.concatenate([a, b])
    union = MeshSurface(m.vertices, m.faces)
    seam = union.project([0.019, 0.0, 0.1])  # on the top plane, 1 mm from the seam
    assert np.allclose(seam.normal, [0, 0, 1])
    assert union.flat_around(seam, 0.004, 0.001)
    assert not union.flat_around(union.project([0.059, 0.0, 0.1]), 0.004, 0.001)  # the far edge

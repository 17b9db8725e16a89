"""A triangle mesh as an object surface: flat facets carrying a smooth normal field.

Normal field: **interpolated vertex normals (Phong)**, with creases kept. Each face's
normal at each of its vertices is the angle-weighted mean (Thuermer & Wuethrich) of the
normals of the faces around that vertex that lie within ``CREASE`` (45 deg) of its own; at
a point of a face the normal is the barycentric blend of its three corner normals,
normalized. Across an edge between faces less than the crease apart the field is
continuous (its derivative jumps), so the Object Prerogative's migration and the derivative
wrenches see curvature where the mesh approximates a curved surface; a box's face stays
flat up to its sharp edges, where the normal jumps as the object's does.

Closest-point projection: coal's BVH (OBBRSS) distance from a point to the triangles, then
barycentric coordinates in the face found. Positions stay on the facets. Moving along a
tangent t_k (orthogonal to the smooth normal n) and re-projecting moves the point by
P_f t_k, the part of t_k in the face's plane (P_f = I - n_f n_f^T), and the normal by
dn/dp P_f t_k: ``dn_ds`` and the tangent-frame rates are these exact rates, and
``shape_operator`` is their symmetric part in the tangent plane. P_f t_k differs from t_k
by the angle between n and the face normal n_f, the tessellation error.

Surface coordinates: none global (like the rounded box); a point's ``patch`` names its face
(``"face 12"``), and migration moves along the tangents and re-projects. Inside or outside:
the generalized winding number (sum of the triangles' solid angles over 4 pi), which is
exact for closed meshes, also for several overlapping closed bodies in one file.
"""

from __future__ import annotations

from collections.abc import Iterator

import coal
import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array, IntArray
from robot_models.errors import ShapeError
from robot_models.surfaces.base import Projection, Surface, SurfacePoint
from robot_models.surfaces.mesh_normals import corner_normals, tangent_rates

MIN_FACES = 4
CREASE = np.radians(45.0)  # [rad] faces further apart than this do not blend their normals


def _bodies(n_vertices: int, F: IntArray, P: Array) -> list[tuple[IntArray, Array, Array]]:
    """The mesh's connected pieces: each one's faces and bounding box (lo, hi)."""
    # Imported here: scipy.sparse.csgraph costs about 0.13 s at start-up, and a plan on a
    # primitive object never loads a mesh.
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    edges = np.concatenate([F[:, [0, 1]], F[:, [1, 2]]])
    graph = coo_matrix(
        (np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n_vertices, n_vertices)
    )
    _, labels = connected_components(graph, directed=False)
    face_label = labels[F[:, 0]]
    out = []
    for label in np.unique(face_label):
        faces = np.nonzero(face_label == label)[0]
        corners = P[faces].reshape(-1, 3)
        out.append((faces, corners.min(axis=0), corners.max(axis=0)))
    return out


class MeshSurface(Surface):
    """A closed triangle mesh in its object frame (origin at its centre of mass, as
    ``robot_models.mesh_loading`` builds it), posed by T_world_object."""

    kind = "mesh"

    def __init__(
        self,
        vertices: ArrayLike,
        faces: ArrayLike,
        pose: ArrayLike | None = None,
        name: str = "",
        crease: float = CREASE,
    ) -> None:
        super().__init__(pose)
        V = np.array(vertices, dtype=float)
        F = np.array(faces, dtype=np.int64)
        if V.ndim != 2 or V.shape[1] != 3 or not np.all(np.isfinite(V)):
            raise ShapeError("mesh vertices must be an (n, 3) array of finite numbers")
        if F.ndim != 2 or F.shape[1] != 3 or len(F) < MIN_FACES:
            raise ShapeError(f"mesh faces must be an (m, 3) array of m >= {MIN_FACES} triangles")
        if F.min() < 0 or F.max() >= len(V):
            raise ShapeError("a mesh face refers to a vertex that does not exist")
        cross = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        area2 = np.linalg.norm(cross, axis=1)
        scale = float(np.ptp(V, axis=0).max())
        # Zero-area faces (closing T-junctions) are no place for a contact: left out.
        keep = area2 > 1e-10 * scale**2
        if scale <= 0 or keep.sum() < MIN_FACES:
            raise ShapeError("the mesh has fewer than 4 faces of non-zero area")
        F, cross, area2 = F[keep], cross[keep], area2[keep]
        P = V[F]
        self.name = name
        self.vertices, self.faces = V, F
        self._corners = [np.ascontiguousarray(P[:, k]) for k in range(3)]
        self._bodies = _bodies(len(V), F, P)
        self.single_body = len(self._bodies) == 1
        self.face_normals: Array = cross / area2[:, None]
        self.corner_normals = corner_normals(V, F, crease)
        self._radius = float(np.linalg.norm(V, axis=1).max())
        # Barycentrics (b1, b2) = E^+ (p - v0) and the blended normal's rate dm/dp = D E^+.
        E = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=2)  # (m, 3, 2)
        G = np.einsum("mia,mib->mab", E, E)
        self._E_pinv: Array = np.linalg.solve(G, np.transpose(E, (0, 2, 1)))  # (m, 2, 3)
        N = self.corner_normals
        D = np.stack([N[:, 1] - N[:, 0], N[:, 2] - N[:, 0]], axis=2)  # (m, 3, 2)
        self._dm_dp: Array = D @ self._E_pinv  # (m, 3, 3)
        self.bvh = coal.BVHModelOBBRSS()
        self.bvh.beginModel(len(F), len(V))
        self.bvh.addVertices(V)
        self.bvh.addTriangles(F)
        self.bvh.endModel()
        self._point_shape = coal.Sphere(0.0)
        self._T_point = coal.Transform3s()
        self._identity = coal.Transform3s()
        self._req = coal.DistanceRequest()
        self._res = coal.DistanceResult()

    # --- geometry -----------------------------------------------------------------------
    @property
    def bounding_radius(self) -> float:
        return self._radius

    @property
    def body_faces(self) -> list[IntArray]:
        """The faces (indices into ``faces``) of each connected closed body: one convex
        piece each in a V-HACD file, for a physics engine that collides convex geoms."""
        return [faces for faces, _, _ in self._bodies]

    @property
    def collision_geometry(self) -> coal.BVHModelOBBRSS:
        """The mesh as coal's BVH, object frame (for the hand's clearance)."""
        return self.bvh

    def closest_face(self, x: Array) -> tuple[Array, int, float]:
        """The closest surface point to the object-frame point x, its face, its distance."""
        self._res.clear()
        self._T_point.setTranslation(x)
        d = coal.distance(
            self.bvh, self._identity, self._point_shape, self._T_point, self._req, self._res
        )
        return np.array(self._res.getNearestPoint1()), int(self._res.b1), float(d)

    def winding_number(self, x: ArrayLike, faces: slice | IntArray | None = None) -> float:
        """Generalized winding number of the object-frame point x (1 inside a closed body),
        over all faces or the given ones."""
        sel = slice(None) if faces is None else faces
        xa = np.asarray(x, dtype=float)
        a, b, c = (P[sel] - xa for P in self._corners)
        la, lb, lc = (np.sqrt(np.einsum("ij,ij->i", v, v)) for v in (a, b, c))
        bc = np.cross(b, c)
        det = np.einsum("ij,ij->i", a, bc)
        den = (
            la * lb * lc
            + np.einsum("ij,ij->i", a, b) * lc
            + np.einsum("ij,ij->i", b, c) * la
            + np.einsum("ij,ij->i", c, a) * lb
        )
        return float(np.arctan2(det, den).sum() / (2 * np.pi))

    def inside(self, x: ArrayLike) -> bool:
        """Inside any closed body: its winding number, for the bodies whose bounding box
        holds x."""
        xa = np.asarray(x, dtype=float)
        for faces, lo, hi in self._bodies:
            if np.all(xa >= lo) and np.all(xa <= hi) and self.winding_number(xa, faces) > 0.5:
                return True
        return False

    def outside_near(self, x: Array, p: Array, face: int) -> bool:
        """Whether x lies outside, given its closest surface point p on ``face``: for one
        closed body the side of the smooth normal where that is clear (|cos| > 0.5), else
        (or for several bodies, whose closest face may be another body's) the winding
        number."""
        v = x - p
        dist = float(np.sqrt(v @ v))
        if self.single_body and dist > 0:
            n, _ = self.smooth_normal(p, face)
            c = float(v @ n) / dist
            if abs(c) > 0.5:
                return c > 0
        return not self.inside(x)

    def signed_distance(self, x: ArrayLike) -> float:
        x = np.asarray(x, dtype=float)
        p, face, d = self.closest_face(x)
        return d if self.outside_near(x, p, face) else -d

    def first_within(self, path: ArrayLike, reach: float) -> tuple[int, float] | None:
        """``Surface.first_within`` for a path of points, point by point but exact with
        fewer queries, since the unsigned distance u(x) to the surface is 1-Lipschitz and
        the open ball of radius u(x) about x holds no surface point:

        - the points after x nearer x than u(x) - reach lie outside with it, farther than
          ``reach`` from the surface: skipped;
        - a point whose ball overlaps the last evaluated point's ball lies on its side
          (the union of the balls is connected and misses the surface): its sign is known
          without the winding number, which is computed only where balls do not overlap
          (and at the first point)."""
        X = np.asarray(path, dtype=float).reshape(-1, 3)
        last: tuple[Array, float, bool] | None = None  # an evaluated point, u, outside
        i = 0
        while i < len(X):
            x = X[i]
            p, face, u = self.closest_face(x)
            if last is not None and float(np.linalg.norm(x - last[0])) < last[1] + u:
                outside = last[2]
            else:
                outside = self.outside_near(x, p, face)
            s = u if outside else -u
            if s <= reach:
                return i, s
            ahead = np.linalg.norm(X[i + 1 :] - x, axis=1) >= u - reach
            i += 1 + (int(np.argmax(ahead)) if ahead.any() else len(ahead))
            last = (x, u, outside)
        return None

    def first_within_each(self, paths: Array, reach: float) -> Iterator[tuple[int, float] | None]:
        """Path by path (``first_within``): a mesh's distances are not cheap in bulk."""
        for path in paths:
            yield self.first_within(path, reach)

    def smooth_normal(self, p: Array, face: int) -> tuple[Array, Array]:
        """The Phong normal n at the face point p and dn/dp (3, 3) within the face."""
        b12 = self._E_pinv[face] @ (p - self.vertices[self.faces[face, 0]])
        b = np.array([1.0 - b12.sum(), b12[0], b12[1]])
        m = b @ self.corner_normals[face]
        norm = float(np.linalg.norm(m))
        n = m / norm
        dm = self._dm_dp[face]
        return n, (dm - np.outer(n, n @ dm)) / norm

    def _closest(self, x: Array) -> tuple[Array, Array, Array, str]:
        p, face, _ = self.closest_face(x)
        n, J = self.smooth_normal(p, face)
        return p, n, J, f"face {face}"

    def projection(self, x: ArrayLike) -> Projection:
        """``project(x)`` whole at once (a mesh's closest point is most of its cost)."""
        return Projection(point=self.project(x))

    def project(self, x: ArrayLike) -> SurfacePoint:
        """The closest surface point to the object-frame point x, with the Phong normal and
        its exact rates along the tangents (the module's docstring)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (3,) or not np.all(np.isfinite(x)):
            raise ShapeError(f"a point must be 3 finite numbers, got {np.asarray(x).tolist()}")
        p, face, _ = self.closest_face(x)
        n, J = self.smooth_normal(p, face)
        nf = self.face_normals[face]
        rate = J - np.outer(J @ nf, nf)  # dn along a tangent t: J P_f t
        t1, t2, dn_ds, dt1_ds, dt2_ds = tangent_rates(n, rate)
        T = np.column_stack([t1, t2])
        B = T.T @ rate @ T
        S = T @ (0.5 * (B + B.T)) @ T.T
        return SurfacePoint(
            position=p,
            normal=n,
            t1=t1,
            t2=t2,
            shape_operator=S,
            dn_ds=dn_ds,
            dt1_ds=dt1_ds,
            dt2_ds=dt2_ds,
            patch=f"face {face}",
        )

    def closest_points(self, X: ArrayLike) -> tuple[Array, IntArray]:
        """(k, 3) closest surface points to the object-frame points X (k, 3), their faces."""
        X = np.asarray(X, dtype=float).reshape(-1, 3)
        P = np.empty_like(X)
        faces = np.empty(len(X), dtype=np.int64)
        for i, x in enumerate(X):
            P[i], faces[i], _ = self.closest_face(x)
        return P, faces

    def posed(self, pose: ArrayLike | None) -> MeshSurface:
        """The same mesh at another pose, sharing its arrays and BVH (no rebuild)."""
        out = object.__new__(MeshSurface)
        out.__dict__.update(self.__dict__)
        Surface.__init__(out, pose)
        out._T_point = coal.Transform3s()
        out._req, out._res = coal.DistanceRequest(), coal.DistanceResult()
        return out

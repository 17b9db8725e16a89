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

import coal
import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array, IntArray
from robot_models.errors import ShapeError
from robot_models.surfaces.base import POLE_COS, Surface, SurfacePoint

MIN_FACES = 4
CREASE = np.radians(45.0)  # [rad] faces further apart than this do not blend their normals


def _unit(a: Array) -> Array:
    out: Array = a / np.linalg.norm(a, axis=-1, keepdims=True)
    return out


def _cross(a: Array, b: Array) -> Array:
    """a x b of two 3-vectors (np.cross costs ~20 us a call; this ~1 us)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def tangent_rates(n: Array, rate: Array) -> tuple[Array, Array, Array, Array, Array]:
    """``surfaces.base.tangent_frame`` (the same convention and formulas), with the normal's
    rate along a tangent t given as ``rate @ t``: t1, t2, dn_ds, dt1_ds, dt2_ds."""
    a = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < POLE_COS else np.array([1.0, 0.0, 0.0])
    na = float(n @ a)
    Pa = a - n * na
    norm = float(np.sqrt(Pa @ Pa))
    t2 = Pa / norm
    t1 = _cross(t2, n)
    dn_ds = np.empty((2, 3))
    dt1_ds = np.empty((2, 3))
    dt2_ds = np.empty((2, 3))
    for k, t in enumerate((t1, t2)):
        dn = rate @ t
        dPa = -(dn * na + n * float(dn @ a))
        dt2 = (dPa - t2 * float(t2 @ dPa)) / norm
        dn_ds[k] = dn
        dt2_ds[k] = dt2
        dt1_ds[k] = _cross(dt2, n) + _cross(t2, dn)
    return t1, t2, dn_ds, dt1_ds, dt2_ds


def corner_normals(V: Array, F: IntArray, crease: float) -> Array:
    """(m, 3 corners, 3) the normal each face uses at each of its vertices: the
    angle-weighted mean of the normals of the faces around that vertex that lie within
    ``crease`` [rad] of this face's normal (smoothing across edges, not across creases)."""
    P = V[F]  # (m, 3 corners, 3)
    n_f = _unit(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
    angle = np.empty(F.shape)
    for k in range(3):
        a = _unit(P[:, (k + 1) % 3] - P[:, k])
        b = _unit(P[:, (k + 2) % 3] - P[:, k])
        angle[:, k] = np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))
    vertex = F.reshape(-1)
    face = np.repeat(np.arange(len(F)), 3)
    weight = angle.reshape(-1)
    order = np.argsort(vertex, kind="stable")
    counts = np.bincount(vertex, minlength=len(V))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    size = counts[vertex[order]]  # the group size of each sorted corner
    first = starts[vertex[order]]
    me = np.repeat(np.arange(len(order)), size)  # each (corner, partner) pair, sorted order
    block = np.repeat(np.cumsum(size) - size, size)
    partner = first[me] + (np.arange(len(me)) - block)
    fi, fj = face[order[me]], face[order[partner]]
    near = np.einsum("ij,ij->i", n_f[fi], n_f[fj]) > np.cos(crease)
    out = np.zeros((len(order), 3))
    contribution = weight[order[partner[near]], None] * n_f[fj[near]]
    np.add.at(out, order[me[near]], contribution)
    return _unit(out).reshape(len(F), 3, 3)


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
        single_body: bool = False,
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
        self.name, self.single_body = name, single_body
        self.vertices, self.faces = V, F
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

    def winding_number(self, x: ArrayLike) -> float:
        """Generalized winding number of the object-frame point x (1 inside a closed body)."""
        P = self.vertices[self.faces] - np.asarray(x, dtype=float)
        a, b, c = P[:, 0], P[:, 1], P[:, 2]
        la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
        det = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("ij,ij->i", a, b) * lc
            + np.einsum("ij,ij->i", b, c) * la
            + np.einsum("ij,ij->i", c, a) * lb
        )
        return float(np.arctan2(det, den).sum() / (2 * np.pi))

    def inside(self, x: ArrayLike) -> bool:
        return self.winding_number(x) > 0.5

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

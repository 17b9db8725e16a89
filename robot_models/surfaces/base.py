"""Analytic object surfaces (paper 2.2.1): geometry at a surface point, projection onto it.

Every quantity of a ``SurfacePoint`` is in the object frame. The surface's ``pose`` is
T_world_object; ``to_object`` / ``to_world`` move points between the two frames.

Tangent-frame convention (used by the contact model and its derivative wrenches): t2 is the
projection of the object's z axis onto the tangent plane, normalized ("toward the top"),
t1 = t2 x n, so (t1, t2, n) is right-handed. Within 30 deg of the z poles the object's x
axis is projected instead. The frame is a smooth function of the normal away from that
switch, so its derivatives along the surface are well defined.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.errors import ShapeError
from robot_models.transforms import inverse, transform_point

POLE_COS = np.cos(np.pi / 6)  # |n . z| above this: the x axis is the tangent reference


@dataclass(frozen=True)
class SurfacePoint:
    """Geometry of one surface point, object frame.

    position p, outward unit normal n, tangent frame (t1, t2) with t1 x t2 = n; along the
    unit tangents: ``dn_ds[k]`` = dn/ds_k (shape operator applied to t_k), ``dt1_ds[k]``,
    ``dt2_ds[k]`` (the tangent frame's rates); position changes by t_k itself. Where the
    shape has surface coordinates, ``uv`` and the rates along them, ``dp_duv[j]`` and
    ``dn_duv[j]`` (j = u, v).
    """

    position: Array
    normal: Array
    t1: Array
    t2: Array
    shape_operator: Array  # (3, 3), symmetric, S n = 0: dn = S dp for tangent dp
    dn_ds: Array  # (2, 3)
    dt1_ds: Array  # (2, 3)
    dt2_ds: Array  # (2, 3)
    patch: str
    uv: tuple[float, float] | None = None
    dp_duv: Array | None = None  # (2, 3)
    dn_duv: Array | None = None  # (2, 3)

    @property
    def tangents(self) -> Array:
        """(2, 3): rows t1, t2."""
        return np.vstack([self.t1, self.t2])

    @property
    def frame(self) -> Array:
        """(3, 3) rotation whose columns are t1, t2, n."""
        return np.column_stack([self.t1, self.t2, self.normal])


class Projection:
    """A surface point found by projection: its outward ``normal`` at once, the whole
    ``point`` (its tangent frame and rates) when first asked, from the same pieces."""

    __slots__ = ("_parts", "_point", "normal")

    def __init__(self, parts: tuple[Any, ...] = (), point: SurfacePoint | None = None) -> None:
        self._parts, self._point = parts, point
        self.normal: Array = point.normal if point is not None else parts[1]

    @property
    def point(self) -> SurfacePoint:
        if self._point is None:
            self._point = Surface._point(*self._parts)
        return self._point


def tangent_frame(n: Array, S: Array) -> tuple[Array, Array, Array, Array, Array]:
    """t1, t2 of the convention and their rates along t1 and t2; also dn_ds (2, 3)."""
    a = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < POLE_COS else np.array([1.0, 0.0, 0.0])
    Pa = a - n * (n @ a)
    norm = float(np.linalg.norm(Pa))
    t2 = Pa / norm
    t1 = _cross(t2, n)
    dn_ds = np.empty((2, 3))
    dt1_ds = np.empty((2, 3))
    dt2_ds = np.empty((2, 3))
    for k, t in enumerate((t1, t2)):
        dn = S @ t
        dPa = -(dn * (n @ a) + n * (dn @ a))
        dt2 = (dPa - t2 * (t2 @ dPa)) / norm
        dn_ds[k] = dn
        dt2_ds[k] = dt2
        dt1_ds[k] = _cross(dt2, n) + _cross(t2, dn)
    return t1, t2, dn_ds, dt1_ds, dt2_ds


def _cross(a: Array, b: Array) -> Array:
    """a x b of two 3-vectors (np.cross costs microseconds of argument handling)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def check_pose(pose: ArrayLike | None) -> Array:
    """A validated rigid transform T_world_object (identity when None)."""
    T = np.eye(4) if pose is None else np.array(pose, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ShapeError("an object pose must be a finite 4x4 homogeneous matrix")
    R = T[:3, :3]
    if (
        np.abs(R.T @ R - np.eye(3)).max() > 1e-6
        or np.linalg.det(R) < 0
        or np.abs(T[3] - [0, 0, 0, 1]).max() > 0
    ):
        raise ShapeError("an object pose must be a rigid transform (orthonormal, det +1)")
    return T


def positive(value: float, name: str) -> float:
    x = float(value)
    if not np.isfinite(x) or x <= 0:
        raise ShapeError(f"{name} must be finite and > 0, got {value!r}")
    return x


class Surface(ABC):
    """A closed analytic surface bounding a solid object, with a pose in the world."""

    kind: str = "surface"
    has_coordinates: bool = False

    def __init__(self, pose: ArrayLike | None = None) -> None:
        self.pose = check_pose(pose)
        self._pose_inv = inverse(self.pose)

    # --- what each shape provides -------------------------------------------------------
    @abstractmethod
    def _closest(self, x: Array) -> tuple[Array, Array, Array, str]:
        """Closest surface point to x (object frame): p, n, shape operator S, patch."""

    @abstractmethod
    def inside(self, x: ArrayLike) -> bool:
        """Whether the object-frame point x is inside the solid."""

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius [m] of the smallest origin-centred sphere holding the object."""

    def _coordinates(self, p: Array, patch: str) -> tuple[float, float]:
        raise ShapeError(f"a {self.kind} has no surface coordinates (u, v)")

    def _at(self, u: float, v: float) -> tuple[Array, Array, Array, str, Array, Array]:
        """p, n, S, patch, dp_duv (2, 3), dn_duv (2, 3) at coordinates (u, v)."""
        raise ShapeError(f"a {self.kind} has no surface coordinates (u, v)")

    # --- common API ---------------------------------------------------------------------
    def project(self, x: ArrayLike) -> SurfacePoint:
        """The closest surface point to the object-frame point x (inside or outside)."""
        return self._point(*self._projected(x))

    def projection(self, x: ArrayLike) -> Projection:
        """``project(x)`` with its outward normal now and its surface point (the tangent
        frame and its rates) when asked, bit for bit the same: for a search that compares
        the normals of many points and keeps few (the closing search's touches)."""
        return Projection(self._projected(x))

    def _projected(self, x: ArrayLike) -> tuple[Any, ...]:
        """``_point``'s arguments for the closest surface point to x."""
        x = np.asarray(x, dtype=float)
        if x.shape != (3,) or not np.all(np.isfinite(x)):
            raise ShapeError(f"a point must be 3 finite numbers, got {np.asarray(x).tolist()}")
        if self.has_coordinates:
            p, _, _, patch = self._closest(x)
            return self._at_coordinates(*self._coordinates(p, patch))
        return self._closest(x)

    def _at_coordinates(self, u: float, v: float) -> tuple[Any, ...]:
        """``_point``'s arguments at coordinates (u, v)."""
        if not (np.isfinite(u) and np.isfinite(v)):
            raise ShapeError(f"surface coordinates must be finite, got ({u}, {v})")
        p, n, S, patch, dp_duv, dn_duv = self._at(float(u), float(v))
        return p, n, S, patch, (float(u), float(v)), dp_duv, dn_duv

    def point_at(self, u: float, v: float) -> SurfacePoint:
        """The surface point at coordinates (u, v), with the rates along u and v."""
        return self._point(*self._at_coordinates(u, v))

    def signed_distance(self, x: ArrayLike) -> float:
        """Distance [m] from the object-frame point x to the surface, negative inside."""
        x = np.asarray(x, dtype=float)
        p, _, _, _ = self._closest(x)
        d = float(np.linalg.norm(x - p))
        return -d if self.inside(x) else d

    def signed_distances(self, X: ArrayLike) -> Array:
        """``signed_distance`` of many object-frame points (N, 3) at once (N,); shapes with a
        closed form override it, the rest evaluate point by point."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return np.array([self.signed_distance(x) for x in X])

    def flat_around(self, point: SurfacePoint, radius: float, depth: float) -> bool:
        """Whether the surface carries on around ``point`` for ``radius`` [m] in every tangent
        direction, bending away from the tangent plane by less than ``depth`` [m] there: the
        points ``radius`` out along eight tangent directions and ``depth`` below the tangent
        plane all lie inside the object. False at an edge or a corner, and on a bump sharper
        than a sphere of radius about radius^2 / (2 depth): where a fingertip's contact
        would roll off its site."""
        angles = np.arange(8) * (np.pi / 4)
        probes = (
            point.position
            + radius * (np.cos(angles)[:, None] * point.t1 + np.sin(angles)[:, None] * point.t2)
            - depth * point.normal
        )
        return bool(np.all(self.signed_distances(probes) < 0))

    def first_within(self, path: ArrayLike, reach: float) -> tuple[int, float] | None:
        """The first of the object-frame points ``path`` (N, 3), in order, whose signed
        distance is at most ``reach`` [m], and that distance; None when none is. A shape
        whose distances are cheap in bulk takes them all at once (this default); a mesh
        skips the points its distances prove farther (``MeshSurface.first_within``)."""
        d = self.signed_distances(path)
        hits = np.flatnonzero(d <= reach)
        return None if not len(hits) else (int(hits[0]), float(d[hits[0]]))

    def first_within_each(self, paths: Array, reach: float) -> Iterator[tuple[int, float] | None]:
        """``first_within`` of each path of ``paths`` (S, N, 3), in order, lazily: a caller
        that stops at the first path it accepts asks no more. A shape whose distances are
        cheap in bulk takes every path's at once (this default: one pass, not S); a mesh
        queries path by path (``MeshSurface``)."""
        S, N = paths.shape[:2]
        d = self.signed_distances(paths.reshape(-1, 3)).reshape(S, N)
        within = d <= reach
        for s in range(S):
            hits = np.flatnonzero(within[s])
            yield None if not len(hits) else (int(hits[0]), float(d[s, hits[0]]))

    def to_object(self, x_world: ArrayLike) -> Array:
        return transform_point(self._pose_inv, x_world)

    def to_world(self, x_object: ArrayLike) -> Array:
        return transform_point(self.pose, x_object)

    def project_world(self, x_world: ArrayLike) -> SurfacePoint:
        """Closest surface point to a world point (the result is in the object frame)."""
        return self.project(self.to_object(x_world))

    @staticmethod
    def _point(
        p: Array,
        n: Array,
        S: Array,
        patch: str,
        uv: tuple[float, float] | None = None,
        dp_duv: Array | None = None,
        dn_duv: Array | None = None,
    ) -> SurfacePoint:
        t1, t2, dn_ds, dt1_ds, dt2_ds = tangent_frame(n, S)
        return SurfacePoint(
            position=p,
            normal=n,
            t1=t1,
            t2=t2,
            shape_operator=S,
            dn_ds=dn_ds,
            dt1_ds=dt1_ds,
            dt2_ds=dt2_ds,
            patch=patch,
            uv=uv,
            dp_duv=dp_duv,
            dn_duv=dn_duv,
        )

"""The object as coal sees it: its collision shape, a geometry's bounding sphere, and the
sign of a distance to a mesh (a hand geometry wholly inside the mesh touches no triangle:
coal's distance is then its distance to the surface, negated here)."""

from __future__ import annotations

import coal
import numpy as np

from robot_models.arrays import Array
from robot_models.surfaces import Cylinder, Ellipsoid, RoundedBox, Sphere, Surface
from robot_models.surfaces.mesh import MeshSurface
from solvers.errors import SubproblemError


def object_shape(surface: Surface) -> coal.CollisionGeometry:
    if isinstance(surface, Cylinder):
        return coal.Cylinder(surface.radius, surface.height)
    if isinstance(surface, Sphere):
        return coal.Sphere(surface.radius)
    if isinstance(surface, Ellipsoid):
        return coal.Ellipsoid(*surface.semi_axes)
    if isinstance(surface, RoundedBox):
        return coal.Box(*(2 * surface.half_extents))
    if isinstance(surface, MeshSurface):
        return surface.collision_geometry
    raise SubproblemError(f"no collision shape for a {surface.kind}")


def bounding_sphere(geometry: coal.CollisionGeometry) -> tuple[Array, float]:
    """A sphere holding the geometry, in its own frame: its centre and radius [m]."""
    geometry.computeLocalAABB()
    return np.array(geometry.aabb_center, dtype=float), float(geometry.aabb_radius)


def mesh_sign(surface: MeshSurface, res: coal.DistanceResult, d: float) -> float:
    """d, or -d when the hand's nearest point lies inside the mesh (object frame)."""
    q = surface.to_object(res.getNearestPoint1())
    p = surface.to_object(res.getNearestPoint2())
    # coal names the mesh's triangle in b1 when the hand's geometry is a primitive (b2 is
    # then -1), in b2 when both are meshes.
    face = int(res.b2) if res.b2 >= 0 else int(res.b1)
    if 0 <= face < len(surface.faces):
        return d if surface.outside_near(q, p, face) else -d
    return d if not surface.inside(q) else -d

"""Meshes of a plan's scene, in metres: the object (one function for every shape), arrows,
friction cones, spheres, frame axes and tubes along a path, each painted with one PBR
material (glTF keeps it; an alpha below 1 blends)."""

from __future__ import annotations

import itertools
from typing import cast

import numpy as np
import trimesh
from numpy.typing import ArrayLike
from trimesh.visual import TextureVisuals
from trimesh.visual.material import PBRMaterial

from robot_models.arrays import Array
from schemas.objects import BoxObject, CylinderObject, EllipsoidObject, ObjectModel, SphereObject
from service.mappers.geometry import pose_to_matrix, surface_of

RGBA = tuple[float, float, float, float]
OBJECT: RGBA = (0.79, 0.84, 0.89, 0.7)
SITE: RGBA = (0.56, 0.27, 0.68, 1.0)
FORCE: RGBA = (0.83, 0.33, 0.0, 1.0)
CONE: RGBA = (0.95, 0.77, 0.06, 0.35)
HAND: RGBA = (0.17, 0.24, 0.31, 1.0)
IDLE: RGBA = (0.50, 0.55, 0.55, 1.0)
ARM: RGBA = (0.60, 0.62, 0.66, 1.0)
PATH: RGBA = (0.16, 0.50, 0.73, 1.0)
AXES: tuple[RGBA, RGBA, RGBA] = (
    (0.91, 0.3, 0.24, 1.0),
    (0.15, 0.68, 0.38, 1.0),
    (0.16, 0.5, 0.73, 1.0),
)


def painted(mesh: trimesh.Trimesh, rgba: RGBA, name: str = "") -> trimesh.Trimesh:
    """``mesh`` with one material of colour ``rgba`` (linear, 0-1), blended when a < 1."""
    mesh.visual = TextureVisuals(
        material=PBRMaterial(
            name=name or None,
            baseColorFactor=[float(c) for c in rgba],
            metallicFactor=0.0,
            roughnessFactor=0.7,
            alphaMode="BLEND" if rgba[3] < 1 else "OPAQUE",
            doubleSided=rgba[3] < 1,
        )
    )
    return mesh


def join(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One mesh of several."""
    return cast(trimesh.Trimesh, trimesh.util.concatenate(parts))


def rounded_box(half_extents: Array, edge_radius: float) -> trimesh.Trimesh:
    """The rounded box: a sphere of the edge radius whose vertices are pushed out by the
    inner half extents in their octant (the Minkowski sum's vertices, exactly)."""
    s = trimesh.creation.icosphere(subdivisions=3, radius=edge_radius)
    inner = np.asarray(half_extents, float) - edge_radius
    v = s.vertices + np.sign(np.round(s.vertices / edge_radius, 9)) * inner
    return trimesh.Trimesh(v, s.faces, process=False)


def object_mesh(obj: ObjectModel) -> trimesh.Trimesh:
    """The object's surface as a mesh in the world frame [m] (its pose applied)."""
    if isinstance(obj, CylinderObject):
        m = trimesh.creation.cylinder(radius=obj.radius, height=obj.height, sections=64)
    elif isinstance(obj, SphereObject):
        m = trimesh.creation.icosphere(subdivisions=4, radius=obj.radius)
    elif isinstance(obj, EllipsoidObject):
        m = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
        m.apply_scale(np.asarray(obj.semi_axes, float))
    elif isinstance(obj, BoxObject):
        m = rounded_box(np.asarray(obj.half_extents, float), obj.edge_radius)
    else:  # a mesh object (or any surface that keeps its triangles), posed by the mapper
        surface = surface_of(obj)
        V, F = getattr(surface, "vertices", None), getattr(surface, "faces", None)
        if V is None or F is None:
            raise TypeError(f"no scene geometry for object model {type(obj).__name__}")
        m = trimesh.Trimesh(np.asarray(V, float), np.asarray(F, int), process=False)
        m.apply_transform(surface.pose)
        return painted(m, OBJECT, "object")
    m.apply_transform(pose_to_matrix(obj.pose))
    return painted(m, OBJECT, "object")


def _along(mesh: trimesh.Trimesh, start: Array, direction: Array) -> trimesh.Trimesh:
    """``mesh`` (built along +z from the origin) turned onto ``direction`` from ``start``."""
    T = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], direction)
    T[:3, 3] = start
    mesh.apply_transform(T)
    return mesh


def arrow(tail: ArrayLike, head: ArrayLike, radius: float, rgba: RGBA = FORCE) -> trimesh.Trimesh:
    """A shaft and a head from ``tail`` to ``head`` [m]."""
    d = np.asarray(head, float) - np.asarray(tail, float)
    length = float(np.linalg.norm(d))
    tip = min(0.35 * length, 6 * radius)
    shaft = trimesh.creation.cylinder(radius=radius, height=length - tip, sections=16)
    shaft.apply_translation([0.0, 0.0, (length - tip) / 2])
    cone = trimesh.creation.cone(radius=2.5 * radius, height=tip, sections=16)
    cone.apply_translation([0.0, 0.0, length - tip])
    return painted(_along(join([shaft, cone]), np.asarray(tail, float), d), rgba, "force")


def friction_cone(apex: Array, axis: Array, mu: float, height: float) -> trimesh.Trimesh:
    """The cone of half angle atan(mu) about ``axis`` with its apex at ``apex`` [m]."""
    cone = trimesh.creation.cone(radius=mu * height, height=height, sections=32)
    cone.apply_transform(np.diag([1.0, 1.0, -1.0, 1.0]))  # apex at the origin, opening to +z
    cone.apply_translation([0.0, 0.0, height])
    cone.invert()
    return painted(_along(cone, apex, axis), CONE, "friction_cone")


def sphere(centre: ArrayLike, radius: float, rgba: RGBA) -> trimesh.Trimesh:
    m = trimesh.creation.icosphere(subdivisions=2, radius=radius)
    m.apply_translation(np.asarray(centre, float))
    return painted(m, rgba)


def tube(points: ArrayLike, radius: float, rgba: RGBA = PATH) -> trimesh.Trimesh | None:
    """Cylinders joining consecutive points [m] (None when the points do not move)."""
    pts = np.asarray(points, float)
    parts = [
        trimesh.creation.cylinder(radius=radius, segment=[a, b], sections=8)
        for a, b in itertools.pairwise(pts)
        if np.linalg.norm(b - a) > 1e-6
    ]
    if not parts:
        return None
    return painted(join(parts), rgba, "path")


def frame_axes(length: float) -> dict[str, trimesh.Trimesh]:
    """A frame's x, y, z axes (red, green, blue) from its origin, in that frame."""
    out = {}
    for k, rgba in enumerate(AXES):
        d = np.zeros(3)
        d[k] = length
        out["xyz"[k]] = arrow(np.zeros(3), d, 0.03 * length, rgba)
    return out

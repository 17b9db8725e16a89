"""Poses and object models: wire <-> domain, and the wire's number conventions."""

from __future__ import annotations

import math

import numpy as np

from robot_models.arrays import Array
from robot_models.mesh_loading import MeshError
from robot_models.object_registry import StoredObject, load_object
from robot_models.surfaces import Cylinder, Ellipsoid, RoundedBox, Sphere, Surface
from robot_models.transforms import matrix_to_quaternion, pose_matrix
from schemas.common import Pose, PoseOut
from schemas.objects import (
    BoxObject,
    CylinderObject,
    EllipsoidObject,
    MeshObject,
    ObjectModel,
    SphereObject,
)


def finite_or_none(x: float) -> float | None:
    """A number for the wire: non-finite values (NaN, inf) become null."""
    return float(x) if math.isfinite(x) else None


def floats(a: Array) -> list[float]:
    """An array's entries, row-major, as Python floats."""
    return [float(x) for x in np.asarray(a).reshape(-1)]


def pose_to_matrix(pose: Pose) -> Array:
    """T (4, 4) of a wire pose (position [m], unit quaternion [x, y, z, w])."""
    return pose_matrix(pose.position, pose.quaternion)


def matrix_to_pose(T: Array) -> PoseOut:
    """The wire form of T (4, 4): position [m], quaternion and the row-major matrix."""
    return PoseOut(
        position=[float(x) for x in T[:3, 3]],
        quaternion=[float(x) for x in matrix_to_quaternion(T[:3, :3])],
        matrix=[float(x) for x in T.reshape(-1)],
    )


def pose_out_to_matrix(pose: PoseOut) -> Array:
    """T (4, 4) of a served pose, exactly as it was served (its row-major matrix)."""
    return np.array(pose.matrix).reshape(4, 4)


def surface_of(obj: ObjectModel) -> Surface:
    """The domain surface of a wire object model, at its pose."""
    T = pose_to_matrix(obj.pose)
    if isinstance(obj, CylinderObject):
        return Cylinder(obj.radius, obj.height, pose=T)
    if isinstance(obj, SphereObject):
        return Sphere(obj.radius, pose=T)
    if isinstance(obj, EllipsoidObject):
        return Ellipsoid(obj.semi_axes, pose=T)
    if isinstance(obj, BoxObject):
        return RoundedBox(obj.half_extents, obj.edge_radius, pose=T)
    if isinstance(obj, MeshObject):
        return stored_mesh(obj).surface(T)
    raise TypeError(f"unknown object model {type(obj).__name__}")


def stored_mesh(obj: MeshObject) -> StoredObject:
    """The stored mesh a mesh object names (a file path is resolved by the command line
    before this: over HTTP a path is refused, never read)."""
    if obj.name is None:
        raise MeshError(
            "a mesh path is read only by the command line: upload the mesh "
            "(POST /v1/models/objects) and give its name"
        )
    return load_object(obj.name, obj.scale, hull=obj.repair == "convex_hull")


def object_mass(obj: ObjectModel) -> float | None:
    """[kg] the object's mass: the request's, else (a mesh) its density times the mesh's
    volume, else the stored mesh's mass or density; None: weightless."""
    if obj.mass is not None or not isinstance(obj, MeshObject):
        return obj.mass
    stored = stored_mesh(obj)
    return obj.density * stored.mesh.volume if obj.density is not None else stored.mass

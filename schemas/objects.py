"""Object shapes on the wire, one model per shape, discriminated by ``type``."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from schemas.common import Length, Name, NonNegative, Pose, WireModel

# Object sizes [m] lie in [MIN_LENGTH, MAX_LENGTH] (schemas.common).
Lengths3 = Annotated[list[Length], Field(min_length=3, max_length=3)]


def _origin() -> Pose:
    return Pose(position=[0.0, 0.0, 0.0])


class ObjectBase(WireModel):
    """What every shape has: its pose, and optionally its mass [kg] (the grip forces then
    carry its weight; its centre of mass is the shape's centre)."""

    pose: Pose = Field(default_factory=_origin)
    """T_world_object: the object frame (the shape's centre and axes) in the world frame."""
    mass: Annotated[NonNegative, Field(le=1000)] | None = None
    """[kg] the object's mass (the grip forces then carry its weight); unset: weightless."""


class CylinderObject(ObjectBase):
    """A capped cylinder about its z axis; default the paper's 4 in diameter."""

    type: Literal["cylinder"] = "cylinder"
    """The shape."""
    radius: Length = 0.0508
    """[m]"""
    height: Length = 0.2
    """[m] along the object's z axis, centred on its origin."""


class SphereObject(ObjectBase):
    type: Literal["sphere"] = "sphere"
    """The shape."""
    radius: Length
    """[m]"""


class EllipsoidObject(ObjectBase):
    type: Literal["ellipsoid"] = "ellipsoid"
    """The shape."""
    semi_axes: Lengths3
    """[m] along the object's x, y, z axes."""


class BoxObject(ObjectBase):
    """A box with rounded edges: half extents [m] and an edge radius [m] no larger than the
    smallest half extent."""

    type: Literal["box"] = "box"
    """The shape."""
    half_extents: Lengths3
    """[m] half the box's sides along the object's x, y, z axes."""
    edge_radius: Length
    """[m] the radius of its rounded edges and corners."""

    @model_validator(mode="after")
    def _edge_fits(self) -> BoxObject:
        if self.edge_radius > min(self.half_extents):
            raise ValueError(
                f"edge_radius {self.edge_radius} exceeds the smallest half extent "
                f"{min(self.half_extents)}"
            )
        return self


MAX_MESH_PATH = 4096  # characters of a mesh file's path (command line only)


class MeshObject(ObjectBase):
    """A triangle mesh (docs/meshes.md): a stored one by ``name`` (POST /v1/models/objects),
    or, on the command line only, a file by ``path`` (STL, OBJ, PLY, GLB; relative to the
    request file). ``scale`` multiplies it to metres (a stored mesh's own scale first);
    its frame's origin is its centre of mass. ``mass`` [kg] or ``density`` [kg/m^3] (times
    its volume) override the stored ones; ``repair: "convex_hull"`` plans on its convex
    hull (for an open mesh that cannot be closed)."""

    type: Literal["mesh"] = "mesh"
    """The shape."""
    name: Name | None = None
    """A stored mesh (POST /v1/models/objects)."""
    path: Annotated[str, Field(min_length=1, max_length=MAX_MESH_PATH)] | None = None
    """A mesh file, relative to the request file (command line only)."""
    scale: Annotated[float, Field(gt=0, le=1e3, allow_inf_nan=False)] = 1.0
    """Multiplies the mesh's coordinates to metres (after a stored mesh's own scale)."""
    density: Annotated[float, Field(gt=0, le=1e5, allow_inf_nan=False)] | None = None
    """[kg/m^3] the mass is this times the volume (instead of mass)."""
    repair: Literal["close", "convex_hull"] = "close"
    """An open mesh: close its holes where safe (else refused), or plan on its convex hull."""

    @model_validator(mode="after")
    def _one_source(self) -> MeshObject:
        if (self.name is None) == (self.path is None):
            raise ValueError("a mesh object names a stored mesh (name) or a file (path), one")
        if self.mass is not None and self.density is not None:
            raise ValueError("give a mesh object's mass or its density, not both")
        return self


ObjectModel = Annotated[
    CylinderObject | SphereObject | EllipsoidObject | BoxObject | MeshObject,
    Field(discriminator="type"),
]

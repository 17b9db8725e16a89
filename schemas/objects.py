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
    mass: Annotated[NonNegative, Field(le=1000)] | None = None


class CylinderObject(ObjectBase):
    """A capped cylinder about its z axis; default the paper's 4 in diameter."""

    type: Literal["cylinder"] = "cylinder"
    radius: Length = 0.0508
    height: Length = 0.2


class SphereObject(ObjectBase):
    type: Literal["sphere"] = "sphere"
    radius: Length


class EllipsoidObject(ObjectBase):
    type: Literal["ellipsoid"] = "ellipsoid"
    semi_axes: Lengths3


class BoxObject(ObjectBase):
    """A box with rounded edges: half extents [m] and an edge radius [m] no larger than the
    smallest half extent."""

    type: Literal["box"] = "box"
    half_extents: Lengths3
    edge_radius: Length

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
    name: Name | None = None
    path: Annotated[str, Field(min_length=1, max_length=MAX_MESH_PATH)] | None = None
    scale: Annotated[float, Field(gt=0, le=1e3, allow_inf_nan=False)] = 1.0
    density: Annotated[float, Field(gt=0, le=1e5, allow_inf_nan=False)] | None = None
    repair: Literal["close", "convex_hull"] = "close"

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

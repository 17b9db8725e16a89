"""Object shapes on the wire, one model per shape, discriminated by ``type``."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.common import NonNegative, Pose, Positive, Vector3, WireModel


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
    radius: Positive = 0.0508
    height: Positive = 0.2


class SphereObject(ObjectBase):
    type: Literal["sphere"] = "sphere"
    radius: Positive


class EllipsoidObject(ObjectBase):
    type: Literal["ellipsoid"] = "ellipsoid"
    semi_axes: Vector3


class BoxObject(ObjectBase):
    """A box with rounded edges: half extents [m] and edge radius [m]."""

    type: Literal["box"] = "box"
    half_extents: Vector3
    edge_radius: Positive


ObjectModel = Annotated[
    CylinderObject | SphereObject | EllipsoidObject | BoxObject, Field(discriminator="type")
]

"""Object shapes on the wire, one model per shape, discriminated by ``type``."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.common import Pose, Positive, Vector3, WireModel


def _origin() -> Pose:
    return Pose(position=[0.0, 0.0, 0.0])


class CylinderObject(WireModel):
    """A capped cylinder about its z axis; default the paper's 4 in diameter."""

    type: Literal["cylinder"] = "cylinder"
    radius: Positive = 0.0508
    height: Positive = 0.2
    pose: Pose = Field(default_factory=_origin)


class SphereObject(WireModel):
    type: Literal["sphere"] = "sphere"
    radius: Positive
    pose: Pose = Field(default_factory=_origin)


class EllipsoidObject(WireModel):
    type: Literal["ellipsoid"] = "ellipsoid"
    semi_axes: Vector3
    pose: Pose = Field(default_factory=_origin)


class BoxObject(WireModel):
    """A box with rounded edges: half extents [m] and edge radius [m]."""

    type: Literal["box"] = "box"
    half_extents: Vector3
    edge_radius: Positive
    pose: Pose = Field(default_factory=_origin)


ObjectModel = Annotated[
    CylinderObject | SphereObject | EllipsoidObject | BoxObject, Field(discriminator="type")
]

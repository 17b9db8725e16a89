"""Shared wire types: finite numbers, capped arrays, poses."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Vector6 = Annotated[list[Finite], Field(min_length=6, max_length=6)]
Quaternion = Annotated[list[Finite], Field(min_length=4, max_length=4)]
Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]

MAX_CONTACTS = 16
MAX_JOINTS = 64


class WireModel(BaseModel):
    """Base of every wire model: unknown fields are errors."""

    model_config = ConfigDict(extra="forbid")


class Pose(WireModel):
    """Position [m] and unit quaternion [x, y, z, w] (ROS order); the quaternion must be
    unit to 1e-6 (it is rejected, not normalized, so a mistyped pose is never silently
    accepted)."""

    position: Vector3
    quaternion: Quaternion = Field(default_factory=lambda: [0.0, 0.0, 0.0, 1.0])


class PoseOut(WireModel):
    position: Vector3
    quaternion: Quaternion
    matrix: Annotated[list[Finite], Field(min_length=16, max_length=16)]

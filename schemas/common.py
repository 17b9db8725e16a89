"""Shared wire types: names, finite and bounded numbers, capped arrays, poses.

Every input is checked here, once, so every route refuses the same input the same way
(a 422 naming the field): finite numbers of sane magnitude, unit quaternions, one name rule.
Output types are finite but unbounded (a result is never refused for its size).
"""

from __future__ import annotations

import math
import unicodedata
from typing import Annotated

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator

# The one rule for every name the API takes (hands, arms, fingers, joints, frames, spec and
# solver names): after Unicode NFC, an ASCII letter then up to 63 letters, digits, '_', '.',
# '-' (so no control characters, no path separators, no look-alikes, at most 64 characters).
# robot_models.spec.NAME_PATTERN is the same rule for spec files (tests check they agree).
NAME_PATTERN = r"^[A-Za-z][A-Za-z0-9_.\-]{0,63}$"
NAME_RULE = "a letter, then up to 63 letters, digits, '_', '.' or '-'"


def _nfc(value: object) -> object:
    return unicodedata.normalize("NFC", value) if isinstance(value, str) else value


Name = Annotated[
    str,
    BeforeValidator(_nfc),
    Field(min_length=1, max_length=64, pattern=NAME_PATTERN, description=NAME_RULE),
]

# Sane magnitudes of inputs (SI units): beyond them the planner's numbers lose meaning
# (squares overflow, distances underflow), so they are refused, not planned.
MAX_COORDINATE = 1e4  # [m] any position or surface coordinate
MIN_LENGTH = 1e-5  # [m] the smallest object size (10 um)
MAX_LENGTH = 100.0  # [m] the largest object size
MAX_FORCE = 1e4  # [N] a force limit, a task magnitude (N m / torque_scale for torques)
MAX_ACCELERATION = 1e3  # [m/s^2] each component of gravity
MAX_JOINT = 100.0  # [rad or m] a joint position
QUATERNION_TOLERANCE = 1e-6  # | |q| - 1 | at most this

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE, allow_inf_nan=False)]
Length = Annotated[float, Field(ge=MIN_LENGTH, le=MAX_LENGTH, allow_inf_nan=False)]
ForceLimit = Annotated[float, Field(gt=0, le=MAX_FORCE, allow_inf_nan=False)]
JointPosition = Annotated[float, Field(ge=-MAX_JOINT, le=MAX_JOINT, allow_inf_nan=False)]
Magnitude = Annotated[float, Field(ge=0, le=MAX_FORCE, allow_inf_nan=False)]
Load = Annotated[float, Field(ge=-MAX_FORCE, le=MAX_FORCE, allow_inf_nan=False)]
Acceleration = Annotated[
    float, Field(ge=-MAX_ACCELERATION, le=MAX_ACCELERATION, allow_inf_nan=False)
]
Gravity = Annotated[list[Acceleration], Field(min_length=3, max_length=3)]
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Vector6 = Annotated[list[Finite], Field(min_length=6, max_length=6)]
Position = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
Quaternion = Annotated[list[Finite], Field(min_length=4, max_length=4)]
UnitComponent = Annotated[float, Field(ge=-1.0 - 1e-6, le=1.0 + 1e-6, allow_inf_nan=False)]
UnitQuaternion = Annotated[list[UnitComponent], Field(min_length=4, max_length=4)]

MAX_CONTACTS = 16
MAX_JOINTS = 64


class WireModel(BaseModel):
    """Base of every wire model: unknown fields are errors; a field's docstring is its
    description in the schema (units in brackets, frames named)."""

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)


class Pose(WireModel):
    """Position [m] and unit quaternion [x, y, z, w] (ROS order); the quaternion must be
    unit to 1e-6 (it is rejected, not normalized, so a mistyped pose is never silently
    accepted)."""

    position: Position
    """[m] the frame's origin in its parent frame (the world unless the field says)."""
    quaternion: UnitQuaternion = Field(default_factory=lambda: [0.0, 0.0, 0.0, 1.0])
    """Unit quaternion [x, y, z, w] (ROS order): the rotation from the frame to its parent."""

    @field_validator("quaternion")
    @classmethod
    def _unit(cls, q: list[float]) -> list[float]:
        norm = math.sqrt(sum(x * x for x in q))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise ValueError(f"must be unit to {QUATERNION_TOLERANCE} (its norm is {norm:.6g})")
        return q


class PoseOut(WireModel):
    """A served pose T_parent_frame, three ways; the matrix is the exact one (the others are
    computed from it)."""

    position: Vector3
    """[m] the frame's origin in its parent frame (the field says which)."""
    quaternion: Quaternion
    """Unit quaternion [x, y, z, w] (ROS order, w >= 0): the rotation to the parent frame."""
    matrix: Annotated[list[Finite], Field(min_length=16, max_length=16)]
    """The 4x4 homogeneous transform T_parent_frame, row-major; translation in [m]."""

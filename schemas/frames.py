"""Where the hand sits on the arm and the arm in the world, and how the hand approaches
(``PlanRequest.frames``). Unset, each is today's default: the arm's base at the world
origin, the default mount, the palm frame as the end effector, 5 cm along the palm's +x."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import ConfigDict, Field, field_validator, model_validator

from schemas.common import Name, Pose, Vector3, WireModel

DEFAULT_APPROACH_DISTANCE = 0.05  # [m]
MAX_APPROACH_DISTANCE = 2.0  # [m]

Distance = Annotated[float, Field(ge=0, le=MAX_APPROACH_DISTANCE, allow_inf_nan=False)]


class Approach(WireModel):
    """A straight-line motion of the hand, in the palm frame."""

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)

    direction: Vector3 = Field(default_factory=lambda: [1.0, 0.0, 0.0])
    """Unit vector, palm frame: the direction the palm moves in (for the approach: toward the
    object, so the approach pose is the grasp pose backed off along -direction). Normalized
    if not unit; a zero vector is refused."""
    distance: Distance = DEFAULT_APPROACH_DISTANCE
    """[m] how far the palm moves (moveit's desired_distance); the arm must reach the pose
    this far back (the plan's status says unreachable otherwise)."""
    min_distance: Distance | None = None
    """[m] the least motion that still counts as done (moveit's min_distance); unset: the
    full distance."""

    @field_validator("direction")
    @classmethod
    def _unit(cls, d: list[float]) -> list[float]:
        n = math.sqrt(sum(x * x for x in d))
        if math.isinf(n):  # the squares overflow (1e308): scaled by the largest first
            big = max(abs(x) for x in d)
            d = [x / big for x in d]
            n = math.sqrt(sum(x * x for x in d))
        if not n > 1e-9:
            raise ValueError("must not be the zero vector")
        return [x / n for x in d]

    @model_validator(mode="after")
    def _ordered(self) -> Approach:
        if self.min_distance is not None and self.min_distance > self.distance:
            raise ValueError("min_distance must not exceed distance")
        return self


class Frames(WireModel):
    """The arm's base in the world, the hand on the flange, the end-effector link, the
    approach and retreat motions."""

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)

    arm_base: Pose | None = None
    """T_world_base: the arm's base frame in the world frame (position [m], quaternion
    [x, y, z, w]); unset: the world origin."""
    hand_mount: Pose | None = None
    """T_flange_palm: the palm frame in the arm's flange frame; unset: the palm's back on the
    flange, palm x along the tool axis (flange z), 30 mm out (docs/reference.md)."""
    end_effector_link: Name | None = None
    """The frame the grasp pose is given for: a hand frame fixed to the palm, or the arm's
    flange frame; unset: the hand's palm frame."""
    approach: Approach = Field(default_factory=Approach)
    """The pre-grasp approach: from the approach pose to the grasp pose."""
    retreat: Approach | None = None
    """The post-grasp retreat; unset: the approach reversed (same distances)."""

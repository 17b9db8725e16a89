"""The plan request and the plan (``POST /v1/plans``, ``grasp-society plan``)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from schemas.analysis import (
    ConditioningOut,
    ContactOut,
    FingerOut,
    Forces,
    Grip,
    Metrics,
    SolverFigures,
    Task,
)
from schemas.common import (
    MAX_CONTACTS,
    Coordinate,
    Finite,
    ForceLimit,
    Gravity,
    Name,
    Pose,
    PoseOut,
    Position,
    Vector3,
    WireModel,
)
from schemas.objects import CylinderObject, ObjectModel


class InitialContact(WireModel):
    """A site's starting point: surface coordinates (u, v) or a world point (projected)."""

    u: Coordinate | None = None
    v: Coordinate | None = None
    position: Position | None = None

    @model_validator(mode="after")
    def _one_of(self) -> InitialContact:
        has_uv = self.u is not None and self.v is not None
        if (self.u is None) != (self.v is None):
            raise ValueError("give both 'u' and 'v'")
        if has_uv == (self.position is not None):
            raise ValueError("give either 'u' and 'v', or 'position'")
        return self


class Initial(WireModel):
    hand_pose: Pose | None = None
    contacts: Annotated[dict[Name, InitialContact], Field(max_length=MAX_CONTACTS)] = Field(
        default_factory=dict
    )


class PlanOptions(WireModel):
    solver: Name = "clarabel"
    max_iterations: Annotated[int, Field(ge=1, le=10_000)] = 300
    deadline_s: Annotated[float, Field(gt=0, le=600, allow_inf_nan=False)] = 10.0
    virtual_margin: Annotated[float, Field(ge=0, le=0.05, allow_inf_nan=False)] = 0.003
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    error_model: Literal["socp", "paper"] = "socp"
    capability: Literal["ellipsoid", "torque"] = "ellipsoid"
    hand_method: Literal["virtual", "qp"] = "virtual"
    force_limit: ForceLimit | None = None
    # The automatic hand pose's depth (1: fingertips just off the object's near side, 0: the
    # object's centre at their mean); unset, a few depths are searched (docs/planner.md).
    initial_depth: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] | None = None


class PlanRequest(WireModel):
    """What to grasp, with which hand and fingers, for which task (the paper's Fig. 7 as
    the example)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "hand": "utah_mit",
                    "arm": "puma560",
                    "object": {
                        "type": "cylinder",
                        "radius": 0.0508,
                        "height": 0.2,
                        "pose": {"position": [0.5, 0.0, 0.3], "quaternion": [0, 0, 0, 1]},
                    },
                    "fingers": ["thumb", "index", "middle", "ring"],
                    "task": {"stability": [1, 1, 1, 1, 1, 1], "anticipated": [0, 0, 0, 0, 0, 0]},
                    "friction": 0.5,
                }
            ]
        },
    )

    hand: Name | None = "utah_mit"
    arm: Name | None = None
    object: ObjectModel = Field(default_factory=CylinderObject)
    fingers: Annotated[list[Name], Field(min_length=1, max_length=MAX_CONTACTS)]
    fixed_contacts: Annotated[list[Name], Field(max_length=MAX_CONTACTS)] = Field(
        default_factory=list
    )
    task: Task = Field(default_factory=Task)
    friction: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = 0.5
    gravity: Gravity | None = None  # [m/s^2] world frame; (0, 0, -9.81) with object.mass
    grip: Grip = Field(default_factory=Grip)
    initial: Initial = Field(default_factory=Initial)
    options: PlanOptions = Field(default_factory=PlanOptions)

    @model_validator(mode="after")
    def _consistent(self) -> PlanRequest:
        if len(set(self.fingers)) != len(self.fingers):
            raise ValueError("fingers must not repeat")
        unknown = set(self.fixed_contacts) - set(self.fingers)
        if unknown:
            raise ValueError(f"fixed_contacts names {sorted(unknown)}, which are not fingers")
        extra = set(self.initial.contacts) - set(self.fingers)
        if extra:
            raise ValueError(f"initial.contacts names {sorted(extra)}, which are not fingers")
        if self.hand is None and self.initial.hand_pose is not None:
            raise ValueError("initial.hand_pose needs a hand")
        return self


class TrajectoryConditioning(WireModel):
    weight: Finite
    index: Finite


class TrajectoryStep(WireModel):
    iteration: int
    agent: Literal["initial", "object", "hand"]
    task_error: Finite | None
    hand_pose: PoseOut | None
    contacts: list[Vector3]
    conditioning: dict[str, TrajectoryConditioning]


class Plan(WireModel):
    id: str
    # met: the task is met and grip forces hold the object; best_effort: converged without
    # that (the best this contact system can do); see docs/planner.md for every status.
    status: Literal["met", "best_effort", "stalled", "deadline", "infeasible", "unreachable"]
    message: str
    hand: str | None
    hand_pose: PoseOut | None
    contacts: list[ContactOut]
    fingers: list[FingerOut]  # every finger of the hand: site holders first, then idle ones
    metrics: Metrics
    forces: Forces
    clearance: dict[str, Finite]
    trajectory: list[TrajectoryStep]
    iterations: int
    solver: SolverFigures


__all__ = ["ConditioningOut", "Plan", "PlanRequest"]

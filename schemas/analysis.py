"""The analysis request and response (``POST /v1/analyses``, ``grasp-society analyze``)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from schemas.common import (
    MAX_CONTACTS,
    MAX_JOINTS,
    Finite,
    ForceLimit,
    Gravity,
    JointPosition,
    Load,
    Magnitude,
    Name,
    Pose,
    Position,
    Vector3,
    WireModel,
)
from schemas.objects import ObjectModel


class Task(WireModel):
    """Omega_R (magnitudes per degree of freedom, both senses) and Omega_T (the anticipated
    load the fingers must exert), [N, N m]; in the object frame unless ``frame`` says world.
    A task asks for something: not every magnitude and load zero."""

    stability: Annotated[list[Magnitude], Field(min_length=6, max_length=6)] = Field(
        default_factory=lambda: [1.0] * 6
    )
    anticipated: Annotated[list[Load], Field(min_length=6, max_length=6)] = Field(
        default_factory=lambda: [0.0] * 6
    )
    frame: Literal["object", "world"] = "object"
    torque_scale: Annotated[float, Field(ge=1e-4, le=100, allow_inf_nan=False)] | None = None

    @model_validator(mode="after")
    def _not_empty(self) -> Task:
        if not any(self.stability) and not any(self.anticipated):
            raise ValueError("the task is empty: every stability magnitude and load is 0")
        return self


class Grip(WireModel):
    """What the grip forces must do besides balancing the load: press every contact with
    at least ``min_normal_force`` [N], inside the friction cone of mu / ``friction_safety``."""

    min_normal_force: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 1.0
    friction_safety: Annotated[float, Field(ge=1, le=100, allow_inf_nan=False)] = 1.5


class ContactSpec(WireModel):
    """A contact given by a world point (projected onto the object) or by a finger."""

    position: Position | None = None
    finger: Name | None = None

    @model_validator(mode="after")
    def _one_of(self) -> ContactSpec:
        if (self.position is None) == (self.finger is None):
            raise ValueError("give exactly one of 'position' or 'finger'")
        return self


class AnalysisOptions(WireModel):
    solver: Name = "clarabel"
    error_model: Literal["socp", "paper"] = "socp"
    capability: Literal["ellipsoid", "torque"] = "ellipsoid"


class AnalysisRequest(WireModel):
    object: ObjectModel
    contacts: Annotated[list[ContactSpec], Field(min_length=1, max_length=MAX_CONTACTS)]
    task: Task = Field(default_factory=Task)
    friction: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = 0.5
    hand: Name | None = None
    hand_pose: Pose | None = None
    joints: Annotated[dict[Name, JointPosition], Field(max_length=MAX_JOINTS)] = Field(
        default_factory=dict
    )
    force_limit: ForceLimit | None = None
    gravity: Gravity | None = None  # [m/s^2] world frame; (0, 0, -9.81) with object.mass
    grip: Grip = Field(default_factory=Grip)
    options: AnalysisOptions = Field(default_factory=AnalysisOptions)

    @model_validator(mode="after")
    def _consistent(self) -> AnalysisRequest:
        by_finger = [c for c in self.contacts if c.finger is not None]
        if by_finger and len(by_finger) != len(self.contacts):
            raise ValueError("contacts are all given by point or all by finger")
        if by_finger and (self.hand is None or self.hand_pose is None):
            raise ValueError("contacts given by finger need 'hand' and 'hand_pose'")
        names = [c.finger for c in by_finger]
        if len(set(names)) != len(names):
            raise ValueError("a finger may hold one contact only")
        return self


class SurfaceCoordinates(WireModel):
    u: Finite
    v: Finite


class ContactOut(WireModel):
    finger: str | None
    position: Vector3
    normal: Vector3
    surface: SurfaceCoordinates | None
    force: Annotated[list[Finite | None], Field(min_length=3, max_length=3)]
    gap: Finite


class ConditioningOut(WireModel):
    weight: Finite
    index: Finite
    singular_values: Annotated[list[Finite], Field(max_length=6)]


class FingerOut(WireModel):
    name: str
    joints: dict[str, Finite]
    conditioning: ConditioningOut


class Metrics(WireModel):
    task_error: Finite | None
    error_vector: Annotated[list[Finite | None], Field(min_length=6, max_length=6)]
    wrench_rank: int
    epsilon: Finite
    min_singular_value: Finite
    isotropy: Finite
    force_closure: bool


class Forces(WireModel):
    """The grip forces: the least squeeze that balances the load (Omega_T and the object's
    weight) with every contact pressed by at least ``min_normal_force`` inside its safety
    cone and each finger within its capability. ``holds`` is False when none exist (the
    contacts' forces are then null)."""

    status: str
    objective: Literal["min_internal", "max_margin", "grip"]
    margin: Finite | None  # [N] min_i (mu f_n,i - |f_t,i|) against the true cones
    holds: bool = False
    min_normal_force: Finite = 0.0  # [N] the grip's, as asked
    friction_safety: Finite = 1.0
    load: Annotated[list[Finite], Field(min_length=6, max_length=6)] = Field(
        default_factory=lambda: [0.0] * 6
    )  # what the fingers exert on the object, object frame [N; N m / torque_scale]


class SolverFigures(WireModel):
    name: str
    solves: int
    solve_time_s: Finite
    total_time_s: Finite


class Analysis(WireModel):
    status: str
    metrics: Metrics
    contacts: list[ContactOut]
    fingers: list[FingerOut]
    forces: Forces
    solver: SolverFigures

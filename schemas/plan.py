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
from schemas.frames import Frames
from schemas.objects import CylinderObject, ObjectModel
from schemas.simulation import Simulation, SimulationOptions


class InitialContact(WireModel):
    """A site's starting point: surface coordinates (u, v) or a world point (projected)."""

    u: Coordinate | None = None
    """The site's first surface coordinate (with v)."""
    v: Coordinate | None = None
    """The site's second surface coordinate (with u)."""
    position: Position | None = None
    """[m] a world point, projected onto the object (instead of u and v)."""

    @model_validator(mode="after")
    def _one_of(self) -> InitialContact:
        has_uv = self.u is not None and self.v is not None
        if (self.u is None) != (self.v is None):
            raise ValueError("give both 'u' and 'v'")
        if has_uv == (self.position is not None):
            raise ValueError("give either 'u' and 'v', or 'position'")
        return self


class Initial(WireModel):
    """Where planning starts; unset parts are chosen by the planner."""

    hand_pose: Pose | None = None
    """T_world_palm to start from (world frame); unset: the planner's automatic pose."""
    contacts: Annotated[dict[Name, InitialContact], Field(max_length=MAX_CONTACTS)] = Field(
        default_factory=dict
    )
    """Starting sites by finger name; unset ones are chosen by the planner."""


class PlanOptions(WireModel):
    solver: Name = "clarabel"
    """The convex solver (GET /v1/solvers lists the installed ones)."""
    max_iterations: Annotated[int, Field(ge=1, le=10_000)] = 300
    """The most conditioning-agent iterations."""
    deadline_s: Annotated[float, Field(gt=0, le=600, allow_inf_nan=False)] = 10.0
    """[s] wall time allowed; the plan stops with status deadline (its best so far)."""
    virtual_margin: Annotated[float, Field(ge=0, le=0.05, allow_inf_nan=False)] = 0.003
    """[m] the gap kept between fingertip spheres and the surface on the virtual object."""
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    """The random seed of every sampled choice (plans are deterministic given it)."""
    error_model: Literal["socp", "paper"] = "socp"
    """The task-error program: a second-order cone program, or the paper's formulation."""
    capability: Literal["ellipsoid", "torque"] = "ellipsoid"
    """The fingers' force capability: their force ellipsoids, or joint torque limits."""
    hand_method: Literal["gradient", "virtual", "qp"] = "gradient"
    """How the hand prerogative moves the hand pose (docs/planner.md)."""
    force_limit: ForceLimit | None = None
    """[N] the largest force per contact; unset: the hand's (1 without a hand)."""
    # The automatic hand pose's depth (1: fingertips just off the object's near side, 0: the
    # object's centre at their mean); unset, a few depths are searched (docs/planner.md).
    initial_depth: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] | None = None
    """The automatic hand pose's depth: 1 fingertips just off the object's near side, 0
    the object's centre at their mean; unset: a few depths are searched."""
    # Given ({} for the defaults), the plan is executed in physics right after planning and
    # the result is the plan's ``simulation`` (docs/physics.md); its time counts against
    # deadline_s. Unset, it is left out of the request's JSON (plan ids stay as they were).
    simulate: SimulationOptions | None = Field(default=None, exclude_if=lambda v: v is None)
    """Given ({} for the defaults): execute the plan in physics after planning (the plan's
    simulation); unset: no simulation."""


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
    """The hand (GET /v1/models/hands); null: point contacts, no hand."""
    arm: Name | None = None
    """The arm carrying the hand (GET /v1/models/arms); null: no arm, and no arm commands."""
    object: ObjectModel = Field(default_factory=CylinderObject)
    """The object to grasp, at its pose in the world frame."""
    fingers: Annotated[list[Name], Field(min_length=1, max_length=MAX_CONTACTS)]
    """The fingers that hold sites (the hand's finger names; any names without a hand)."""
    fixed_contacts: Annotated[list[Name], Field(max_length=MAX_CONTACTS)] = Field(
        default_factory=list
    )
    """Fingers whose sites stay where they start."""
    task: Task = Field(default_factory=Task)
    """What the grasp must do: resist disturbances, exert a load."""
    friction: Annotated[float, Field(ge=0, le=10, allow_inf_nan=False)] = 0.5
    """The Coulomb friction coefficient mu between fingertips and object (no unit)."""
    gravity: Gravity | None = None  # [m/s^2] world frame; (0, 0, -9.81) with object.mass
    """[m/s^2] gravity in the world frame; unset: (0, 0, -9.81) when the object has a mass."""
    grip: Grip = Field(default_factory=Grip)
    """What the grip forces must do besides balancing the load."""
    initial: Initial = Field(default_factory=Initial)
    """Where planning starts."""
    options: PlanOptions = Field(default_factory=PlanOptions)
    """Solver and planner settings."""
    # Unset, it is left out of the request's JSON, so the plan ids of requests without it
    # stay as they were.
    frames: Frames | None = Field(default=None, exclude_if=lambda v: v is None)
    """The arm's base in the world, the hand's mount on the flange, the end-effector link and
    the approach; unset: the defaults (docs/reference.md)."""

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
    """The finger's joint-limit weight W in [0, 1]."""
    index: Finite
    """The finger's weighted manipulability index."""


class TrajectoryStep(WireModel):
    """One step of the planner's search (not a robot trajectory: see /grasp and
    /arm_trajectory for those)."""

    iteration: int
    """The conditioning agent's iteration."""
    agent: Literal["initial", "object", "hand"]
    """Who moved: the start, the object prerogative (sites) or the hand prerogative (pose)."""
    task_error: Finite | None
    """The task error |e| [N] after the step; null when not finite."""
    hand_pose: PoseOut | None
    """T_world_palm after the step (world frame); null without a hand."""
    contacts: list[Vector3]
    """[m] the sites after the step, world frame, in the request's finger order."""
    conditioning: dict[str, TrajectoryConditioning]
    """Each finger's conditioning after the step."""


class Plan(WireModel):
    id: str
    """The plan's id: the first 16 hex digits of the SHA-256 of the request's JSON."""
    # met: the task is met and grip forces hold the object; best_effort: converged without
    # that (the best this contact system can do); see docs/planner.md for every status.
    status: Literal["met", "best_effort", "stalled", "deadline", "infeasible", "unreachable"]
    """met: the task is met and grip forces hold the object; best_effort: converged without
    that; stalled, deadline, infeasible; unreachable: the arm cannot reach (docs/planner.md)."""
    message: str
    """Why the plan ended so, in words."""
    hand: str | None
    """The hand; null: point contacts."""
    hand_pose: PoseOut | None
    """T_world_palm: the palm frame at the grasp, world frame; null without a hand."""
    contacts: list[ContactOut]
    """The contacts, in the request's finger order."""
    fingers: list[FingerOut]  # every finger of the hand: site holders first, then idle ones
    """Every finger of the hand: site holders first, then idle ones."""
    metrics: Metrics
    """Grasp quality of the contacts."""
    forces: Forces
    """The grip forces."""
    clearance: dict[str, Finite]
    """[m] the least distance from the object to the hand's collision geometry, by finger
    and ``palm`` (a site-holding finger's distal body, meant to touch, left out); negative:
    penetrating."""
    trajectory: list[TrajectoryStep]
    """The planner's search, step by step."""
    iterations: int
    """Conditioning-agent iterations run."""
    solver: SolverFigures
    """Solver counts and times."""
    # Present when the request's options.simulate asked for it (left out otherwise).
    simulation: Simulation | None = Field(default=None, exclude_if=lambda v: v is None)
    """The plan executed in physics, when the request's options.simulate asked for it."""


__all__ = ["ConditioningOut", "Plan", "PlanRequest"]

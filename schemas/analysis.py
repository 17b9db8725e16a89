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
    """Omega_R [N, N, N, N m, N m, N m]: the disturbance magnitudes to resist along and
    about x, y, z (both senses), in ``frame``; torques over ``torque_scale`` inside."""
    anticipated: Annotated[list[Load], Field(min_length=6, max_length=6)] = Field(
        default_factory=lambda: [0.0] * 6
    )
    """Omega_T [N, N, N, N m, N m, N m]: the wrench the fingers must exert on the object
    (signed), in ``frame``."""
    frame: Literal["object", "world"] = "object"
    """The frame of stability and anticipated: the object's (its pose) or the world."""
    torque_scale: Annotated[float, Field(ge=1e-4, le=100, allow_inf_nan=False)] | None = None
    """[m] the length that makes torques comparable with forces; unset: the object's
    bounding radius."""

    @model_validator(mode="after")
    def _not_empty(self) -> Task:
        if not any(self.stability) and not any(self.anticipated):
            raise ValueError("the task is empty: every stability magnitude and load is 0")
        return self


class Grip(WireModel):
    """What the grip forces must do besides balancing the load: press every contact with
    at least ``min_normal_force`` [N], inside the friction cone of mu / ``friction_safety``."""

    min_normal_force: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 1.0
    """[N] the least normal force at every contact."""
    friction_safety: Annotated[float, Field(ge=1, le=100, allow_inf_nan=False)] = 1.5
    """The friction cone's safety factor: forces stay inside the cone of mu / this."""
    push_acceleration: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 10.0
    """[m/s^2] the grip also holds through a push of this times the object's mass along
    each world axis, both ways (the physics protocol's default push): the fingers are
    stiffnesses, so each push changes the contact forces by the grasp's stiffness response,
    and those forces must keep the minimum normal force inside the safety cones. 0: the
    load alone. Needs the object's mass (no mass: no push)."""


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
    """A point's surface coordinates on the object: a cylinder's angle about z [rad] and
    height [m] (continued over the caps); a sphere's or ellipsoid's azimuth and elevation
    [rad]; boxes and meshes have none."""

    u: Finite
    """First coordinate: the angle about the object's z axis [rad]."""
    v: Finite
    """Second coordinate: a cylinder's height [m], a sphere's or ellipsoid's elevation [rad]."""


class ContactOut(WireModel):
    finger: str | None
    """The finger holding the site; null: a point contact (no hand)."""
    position: Vector3
    """[m] the contact on the object's surface, world frame."""
    normal: Vector3
    """The object's outward unit surface normal there, world frame."""
    surface: SurfaceCoordinates | None
    """The contact's surface coordinates; null for a shape without them."""
    force: Annotated[list[Finite | None], Field(min_length=3, max_length=3)]
    """[N] the grip force the finger applies to the object (on the object: its normal part
    is along -normal, pressing in), world frame; nulls: no grip forces hold the object."""
    gap: Finite
    """[m] the fingertip sphere's distance from the surface (0: touching; negative:
    penetrating)."""
    on_edge: bool = False
    """The site is on an edge of the object: the surface does not carry on for 4 mm around
    it within 1 mm of its tangent plane (a box's edge, a cylinder's rim), where a fingertip
    touching a few mm off the site rolls off it. The planner avoids such sites."""


class ConditioningOut(WireModel):
    weight: Finite
    """The paper's joint-limit weight W(theta) in [0, 1] (1: mid-range, 0: at a limit)."""
    index: Finite
    """The weighted manipulability index: W times the product of the singular values."""
    singular_values: Annotated[list[Finite], Field(max_length=6)]
    """[m/rad] the fingertip Jacobian's singular values, largest first."""


class FingerOut(WireModel):
    name: str
    """The finger (the hand spec's name)."""
    joints: dict[str, Finite]
    """[rad or m] its joints at the plan's end, by URDF joint name."""
    conditioning: ConditioningOut
    """How well conditioned the finger is there."""


class Metrics(WireModel):
    task_error: Finite | None
    """The task error |e| [N] (torques over the torque scale): how far the contacts are
    from meeting the task; null when not finite."""
    error_vector: Annotated[list[Finite | None], Field(min_length=6, max_length=6)]
    """The error e per degree of freedom [N, N, N, N, N, N] (torques over the torque
    scale), the task's frame."""
    wrench_rank: int
    """The rank of the grasp map G (6: every wrench direction is reached)."""
    epsilon: Finite
    """Ferrari-Canny L1 quality: the largest origin-centred ball in the hull of the contact
    friction-pyramid wrenches (unit normal forces; torques over the torque scale); 0 without
    force closure. No unit (per newton of normal force)."""
    min_singular_value: Finite
    """The grasp map's smallest singular value (torques over the torque scale)."""
    isotropy: Finite
    """sigma_min / sigma_max of the grasp map, in [0, 1]."""
    force_closure: bool
    """Whether the contacts can resist any wrench: rank 6 and a strictly interior internal
    force."""


class Forces(WireModel):
    """The grip forces: the least squeeze that balances the load (Omega_T and the object's
    weight) with every contact pressed by at least ``min_normal_force`` inside its safety
    cone and each finger within its capability. ``holds`` is False when none exist (the
    contacts' forces are then null)."""

    status: str
    """The force program's solver status (optimal, infeasible, ...)."""
    objective: Literal["min_internal", "max_margin", "grip"]
    """What the forces minimize or maximize (grip: the least squeeze)."""
    margin: Finite | None  # [N] min_i (mu f_n,i - |f_t,i|) against the true cones
    """[N] min over contacts of mu f_n - |f_t| against the true friction cones; null: no
    forces hold."""
    holds: bool = False
    """Whether grip forces exist that hold the object (the contacts' forces are then set)."""
    min_normal_force: Finite = 0.0  # [N] the grip's, as asked
    """[N] the grip's minimum normal force, as asked."""
    friction_safety: Finite = 1.0
    """The grip's friction safety factor, as asked."""
    push_acceleration: Finite = 0.0
    """[m/s^2] the grip's push, as asked."""
    pushes_held: bool | None = None
    """Whether the forces also hold through the six pushes of ``push_acceleration`` times
    the mass (each contact's force plus its stiffness response inside its safety cone);
    null: no push was asked (no mass, or a push of 0)."""
    push_sized: Finite | None = None
    """[m/s^2] the push the forces are sized for: ``push_acceleration`` when the fingers
    can hold all of it, else the largest part of it they can (0: none; the forces then
    carry the load alone); null: no push was asked."""
    load: Annotated[list[Finite], Field(min_length=6, max_length=6)] = Field(
        default_factory=lambda: [0.0] * 6
    )  # what the fingers exert on the object, object frame [N; N m / torque_scale]
    """The wrench the fingers exert on the object (Omega_T plus the weight's opposite),
    object frame [N, N, N, N, N, N] (torques over the torque scale)."""


class SolverFigures(WireModel):
    name: str
    """The convex solver used."""
    solves: int
    """How many convex programs were solved."""
    solve_time_s: Finite
    """[s] the time inside the solver."""
    total_time_s: Finite
    """[s] the whole computation's wall time."""


class Analysis(WireModel):
    status: str
    metrics: Metrics
    contacts: list[ContactOut]
    fingers: list[FingerOut]
    forces: Forces
    solver: SolverFigures

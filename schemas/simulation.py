"""Simulations of a plan in physics (``POST /v1/plans/{id}/simulations``, ``grasp-society
simulate``, the plan option ``simulate``): what to run, and what happened
(docs/physics.md)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from schemas.common import Finite, WireModel

Seconds = Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]


class SimulationOptions(WireModel):
    """The disturbance protocol and its thresholds. Defaults: a push of 10 m/s^2 times the
    object's mass along each of +-x, +-y, +-z (world) for 1 s; held when the object moves
    under 2 cm and turns under 15 deg (DexGraspBench's 10 cm, any rotation, is reported
    beside it: ``thresholds`` "dexgraspbench" makes it decide)."""

    push_acceleration: Annotated[float, Field(ge=0, le=100, allow_inf_nan=False)] = 10.0
    push_time: Seconds = 1.0
    settle_time: Seconds = 0.5
    thresholds: Literal["strict", "dexgraspbench", "custom"] = "strict"
    max_displacement: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)] = 0.02  # [m]
    # [deg]; null: any rotation. Used with thresholds "custom" (and "strict": 15).
    max_rotation_deg: Annotated[float, Field(ge=0, le=180, allow_inf_nan=False)] | None = 15.0
    timestep: Annotated[float, Field(ge=1e-4, le=0.005, allow_inf_nan=False)] = 0.001  # [s]
    time_limit_s: Annotated[float, Field(gt=0, le=120, allow_inf_nan=False)] = 30.0
    # Where the squeeze applies each packet's force: "touch" (x_cmd moved with the point
    # where the guarded close found the object: the commanded force at the real contact) or
    # "packet" (x_cmd exactly as the packet gives it: a touch off the planned site adds
    # K (site - touch) to the force). docs/physics.md.
    anchor: Literal["touch", "packet"] = "touch"
    # The fingers' damping ratio from the squeeze on (the grip), for each finger's share of
    # the object's mass along each stiffness direction; 1 is critical for that share, which
    # leaves out the fingers' own inertia (docs/physics.md). While closing it is 1.
    hold_damping_ratio: Annotated[float, Field(ge=0, le=50, allow_inf_nan=False)] = 5.0


class SimulationRequest(WireModel):
    options: SimulationOptions = Field(default_factory=SimulationOptions)


class DirectionOut(WireModel):
    direction: Literal["+x", "-x", "+y", "-y", "+z", "-z"]
    displacement: Finite  # [m] largest during the push, from the settled pose
    rotation: Finite  # [rad]
    held: bool  # under the simulation's thresholds
    held_dexgraspbench: bool  # under 10 cm, any rotation
    max_penetration: Finite  # [m]
    max_contact_force: Finite  # [N]


class Simulation(WireModel):
    """What the Actuation agent saw. status: held (every push held), slipped (some did
    not), dropped (the object left the hand settling under gravity), unstable (the
    simulation diverged), time_limit (its wall-time limit ended it), error (no scene: the
    message says why)."""

    id: str
    plan_id: str
    status: Literal["held", "slipped", "dropped", "unstable", "time_limit", "error"]
    message: str
    held_all: bool  # every direction held under the thresholds
    held_all_dexgraspbench: bool
    directions: list[DirectionOut]
    settle_displacement: Finite | None  # [m] from the planned pose; null: not reached
    settle_rotation: Finite | None  # [rad]
    touched: list[str]  # fingers whose guarded move stopped at contact
    # [m] per touched finger: from where its guarded move touched to its planned site
    touch_offsets: dict[str, Finite] = Field(default_factory=dict)
    max_penetration: Finite  # [m] deepest hand-object penetration
    max_contact_force: Finite  # [N] largest hand-object contact force
    commanded_force: bool  # false: the packets command no force (stiffness only)
    mass: Finite  # [kg] as simulated (the request's, else the default)
    friction: Finite
    timestep: Finite  # [s]
    simulated_time: Finite  # [s]
    wall_time: Finite  # [s]
    options: SimulationOptions


__all__ = ["DirectionOut", "Simulation", "SimulationOptions", "SimulationRequest"]

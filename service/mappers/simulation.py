"""Simulations: the wire options to the Actuation agent's, the stored hand packets to domain
FingerCommands, and the agent's result to its wire form."""

from __future__ import annotations

import math

import numpy as np

from schemas.commands import HandCommandOut
from schemas.simulation import DirectionOut, Simulation, SimulationOptions
from solvers.society.commands import FingerCommand
from solvers.society.physics.types import DEXGRASPBENCH_DISPLACEMENT, SimulationResult
from solvers.society.physics.types import SimulationOptions as DomainOptions


def options_of(o: SimulationOptions) -> DomainOptions:
    if o.thresholds == "strict":
        disp, rot = 0.02, math.radians(15.0)
    elif o.thresholds == "dexgraspbench":
        disp, rot = DEXGRASPBENCH_DISPLACEMENT, None
    else:
        rot = None if o.max_rotation_deg is None else math.radians(o.max_rotation_deg)
        disp = o.max_displacement
    return DomainOptions(
        timestep=o.timestep,
        push_acceleration=o.push_acceleration,
        push_time=o.push_time,
        settle_time=o.settle_time,
        max_displacement=disp,
        max_rotation=rot,
        wall_time_limit=o.time_limit_s,
        anchor=o.anchor,
        hold_damping_ratio=o.hold_damping_ratio,
    )


def finger_commands_of(hand: HandCommandOut) -> list[FingerCommand]:
    """The wire packets (palm frame) as the agent's FingerCommands."""
    out = []
    for f in hand.fingers:
        out.append(
            FingerCommand(
                f.name,
                np.array(f.contact, dtype=float),
                np.array(f.phalange_orientation, dtype=float).reshape(3, 3),
                np.array(f.stiffness, dtype=float).reshape(3, 3),
                None if f.force is None else np.array(f.force, dtype=float),
                np.array(f.x_cmd, dtype=float),
                dict(f.joints),
            )
        )
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def simulation_out(
    sim_id: str, plan_id: str, r: SimulationResult, options: SimulationOptions
) -> Simulation:
    return Simulation(
        id=sim_id,
        plan_id=plan_id,
        status=r.status,
        message=r.message,
        held_all=r.held_all,
        held_all_dexgraspbench=r.held_all_dexgraspbench,
        directions=[
            DirectionOut(
                direction=d.direction,  # type: ignore[arg-type]
                displacement=d.displacement,
                rotation=d.rotation,
                held=d.held,
                held_dexgraspbench=d.held_dexgraspbench,
                max_penetration=d.max_penetration,
                max_contact_force=d.max_contact_force,
            )
            for d in r.directions
        ],
        settle_displacement=_finite(r.settle_displacement),
        settle_rotation=_finite(r.settle_rotation),
        touched=list(r.touched),
        touch_offsets=dict(r.touch_offsets),
        max_penetration=r.max_penetration,
        max_contact_force=r.max_contact_force,
        commanded_force=r.commanded_force,
        mass=r.mass,
        friction=r.friction,
        timestep=r.timestep,
        simulated_time=r.simulated_time,
        wall_time=r.wall_time,
        options=options,
    )

"""The simulation use case: a plan (with its request and hand packets) executed by the
Actuation agent in MuJoCo. A plan with a hand runs its hand's URDF and packets; a plan by
points (no hand) runs free fingertips at its contacts; a plan without a hand pose or
packets is an ``error`` result saying so. Wire types are mapped by
``service.mappers.simulation``."""

from __future__ import annotations

import hashlib
from dataclasses import replace

import numpy as np

from robot_models.registry import load_hand
from schemas.commands import HandCommandOut
from schemas.plan import Plan, PlanRequest
from schemas.simulation import Simulation, SimulationOptions
from service.mappers.geometry import object_mass, pose_out_to_matrix, surface_of
from service.mappers.simulation import finger_commands_of, options_of, simulation_out
from service.wire_packets import hand_commands_from_wire
from solvers.society.actuation_agent import simulate, simulate_fingertips
from solvers.society.physics.types import SimulationResult


def simulation_id(plan_id: str, options: SimulationOptions) -> str:
    """Deterministic: the same plan and options give the same simulation (and result)."""
    return hashlib.sha256(f"{plan_id}:{options.model_dump_json()}".encode()).hexdigest()[:16]


def plan_hand_commands(plan: Plan) -> HandCommandOut | None:
    """The hand packets of a plan from its wire form (what ``plan_grasp`` keeps beside a
    plan; a null force stays null: stiffness only)."""
    return hand_commands_from_wire(plan, null_force="none")


def _result(
    req: PlanRequest, plan: Plan, hand_commands: HandCommandOut | None, options: SimulationOptions
) -> SimulationResult:
    o = options_of(options)
    surface = surface_of(req.object)
    mass = object_mass(req.object)  # a mesh's from its density or its stored mass
    if plan.hand is None:
        if not plan.contacts or any(None in c.force for c in plan.contacts):
            forces = None
        else:
            forces = np.array([c.force for c in plan.contacts], dtype=float)
        P = np.array([c.position for c in plan.contacts], dtype=float)
        N = np.array([c.normal for c in plan.contacts], dtype=float)
        centre = np.asarray(surface.pose, float)[:3, 3]
        N *= np.where(np.einsum("ij,ij->i", N, P - centre) < 0, -1.0, 1.0)[:, None]
        return simulate_fingertips(
            surface, P, N, forces, req.friction, mass, req.gravity, options=o
        )
    if plan.hand_pose is None or hand_commands is None or not hand_commands.fingers:
        return SimulationResult("error", "the plan has no hand pose or no hand packets")
    hand = load_hand(plan.hand)
    joints = {}
    for fo in plan.fingers:
        names = hand.finger(fo.name).joint_names
        if all(j in fo.joints for j in names):
            joints[fo.name] = np.array([fo.joints[j] for j in names], dtype=float)
    return simulate(
        hand,
        surface,
        pose_out_to_matrix(plan.hand_pose),
        finger_commands_of(hand_commands),
        req.friction,
        mass,
        req.gravity,
        joints,
        o,
    )


def run_simulation(
    req: PlanRequest,
    plan: Plan,
    hand_commands: HandCommandOut | None,
    options: SimulationOptions | None = None,
) -> Simulation:
    """The plan ``plan`` of ``req`` executed in physics (wire types in and out)."""
    opts = options or SimulationOptions()
    result = _result(req, plan, hand_commands, opts)
    if object_mass(req.object) is None and result.status in ("slipped", "dropped"):
        # the plan's grip carries no weight; the physics needs one: say so where it fails
        note = (
            f"; the request gives no object mass: simulated at {result.mass:g} kg, while "
            "the plan's grip carries no weight (give object.mass)"
        )
        result = replace(result, message=result.message + note)
    return simulation_out(simulation_id(plan.id, opts), plan.id, result, opts)


def with_simulation(
    req: PlanRequest,
    plan: Plan,
    hand_commands: HandCommandOut | None,
    options: SimulationOptions | None,
) -> Plan:
    """The plan with its simulation inside (the plan option ``simulate``)."""
    sim = run_simulation(req, plan, hand_commands, options)
    return plan.model_copy(update={"simulation": sim})

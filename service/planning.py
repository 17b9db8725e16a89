"""The service's use cases, computed from domain objects: plan a grasp (and the hand's
command packets, kept beside the plan), analyse a grasp, and the packets of a stored plan
(the arm's depends on the arm asked for, so it is computed when asked). Models are loaded
here; wire types are mapped by ``service.mappers``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robot_models.arrays import Array
from robot_models.errors import UnknownModelError
from robot_models.hand import Hand
from robot_models.mesh_loading import MeshError
from robot_models.object_registry import object_digest
from robot_models.registry import load_arm, load_hand
from robot_models.workspace import BuildParameters, Progress, load_or_build
from schemas.analysis import Analysis, AnalysisRequest
from schemas.commands import Commands, HandCommandOut
from schemas.frames import Frames
from schemas.objects import MeshObject
from schemas.plan import Plan, PlanRequest
from service.errors import InvalidRequestError
from service.mappers.analysis import analysis_out, solver_options, task_of
from service.mappers.commands import arm_command_out, hand_command_out
from service.mappers.geometry import object_mass, pose_out_to_matrix, pose_to_matrix, surface_of
from service.mappers.grasp import mounting_of
from service.mappers.plan import plan_out, plan_problem_of
from solvers.society import conditioning_agent
from solvers.society.analysis import analyze_hand, analyze_points
from solvers.society.commands import (
    ArmCommand,
    FingerCommand,
    contact_curvature,
    finger_command,
    mounted_arm_command,
)
from solvers.society.evaluation import HandPlacement
from solvers.society.plan import GraspPlan, PlanProblem


def plan_id(request_json: str, identity: str = "") -> str:
    """Deterministic: the same request (its JSON) on the same models (``identity``: what
    its names stand for, ``model_identity``) gives the same id, and the same plan."""
    text = request_json if not identity else f"{request_json}\n{identity}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def model_identity(req: PlanRequest) -> str:
    """What the request's names stand for beyond its JSON: a stored mesh's content
    (``object_digest``; "missing" for an unknown name), so that the name given to another
    mesh gives another plan id. Empty when the request names no stored mesh: its id is its
    JSON's alone."""
    obj = req.object
    if not isinstance(obj, MeshObject) or obj.name is None:
        return ""
    try:
        return f"object {obj.name} {object_digest(obj.name)}"
    except (UnknownModelError, MeshError):
        return f"object {obj.name} missing"


def request_plan_id(req: PlanRequest) -> str:
    """The request's plan id (``plan_id`` of its JSON and ``model_identity``)."""
    return plan_id(req.model_dump_json(), model_identity(req))


def check_fingers(req: PlanRequest) -> None:
    """The request's hand exists and has its fingers (a RobotModelError otherwise)."""
    if req.hand is not None:
        hand = load_hand(req.hand)
        for f in req.fingers:
            hand.finger(f)


# --- plan -----------------------------------------------------------------------------------


def plan_problem(
    req: PlanRequest,
    cache_dir: Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> PlanProblem:
    """The domain problem of a request: its hand loaded, the fingers' workspace models loaded
    from ``cache_dir`` or built (``progress`` hears of builds)."""
    surface = surface_of(req.object)
    hand = load_hand(req.hand) if req.hand is not None else None
    workspaces = (
        {}
        if hand is None
        else {f: load_or_build(hand, f, cache_dir, params, progress) for f in req.fingers}
    )
    return plan_problem_of(req, surface, hand, workspaces)


@dataclass(frozen=True)
class PlannedGrasp:
    """A plan in its wire form, and its hand's command packets (None: no hand pose)."""

    plan: Plan
    hand_commands: HandCommandOut | None


def finger_commands(hand: Hand, result: GraspPlan) -> tuple[FingerCommand, ...] | None:
    """Each site-holding finger's packet (palm frame) from the plan's contact reports and
    final joints; None when the plan has no hand pose."""
    state = result.state
    if state.T_world_palm is None:
        return None
    T_world_palm = np.array(state.T_world_palm, dtype=float)
    placement = HandPlacement(hand, T_world_palm, state.joints)
    out = []
    for c in result.evaluation.contacts:
        if c.finger is None:  # a point contact: no finger to command
            continue
        # Without grip forces the contact reports none, and the packet commands none.
        force = np.asarray(c.force, dtype=float) if np.all(np.isfinite(c.force)) else None
        out.append(
            finger_command(
                hand,
                c.finger,
                np.array(placement.q(c.finger), dtype=float),
                T_world_palm,
                np.array(c.position, dtype=float),
                np.array(c.normal, dtype=float),
                force,
                curvature=contact_curvature(c.point.shape_operator),
            )
        )
    return tuple(out)


def plan_grasp(
    req: PlanRequest,
    pid: str,
    cache_dir: Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> PlannedGrasp:
    """Plan the request (its id ``pid``); with a hand, also the hand's command packets."""
    problem = plan_problem(req, cache_dir, params, progress)
    result = conditioning_agent.plan(problem)
    hand_commands = None
    if problem.hand is not None:
        fingers = finger_commands(problem.hand, result)
        if fingers is not None:
            hand_commands = hand_command_out(problem.hand.name, fingers)
    plan = arm_reach(req, plan_out(pid, req, result))
    if req.options.simulate is not None:  # the Actuation agent, right after planning
        from service.simulation import with_simulation

        plan = with_simulation(req, plan, hand_commands, req.options.simulate)
    return PlannedGrasp(plan, hand_commands)


def run_plan(
    req: PlanRequest,
    cache_dir: Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> Plan:
    """A plan request in, the plan out (wire types). ``progress`` hears of workspace-model
    builds (the first plan of a hand builds them)."""
    if req.options.simulate is not None:  # needs the hand packets: planned with them
        return plan_grasp(req, request_plan_id(req), cache_dir, params, progress).plan
    result = conditioning_agent.plan(plan_problem(req, cache_dir, params, progress))
    return arm_reach(req, plan_out(request_plan_id(req), req, result))


ARM_FAILED_STATUSES = ("deadline", "infeasible", "unreachable")  # kept; the reach is noted


def arm_reach(req: PlanRequest, plan: Plan) -> Plan:
    """With an arm named, its reach is part of the plan's status: a hand pose (or its
    approach pose) that the arm's IK cannot reach ends ``unreachable``, saying so. The
    IK is the one the arm's command packet runs, on the same pose."""
    if req.arm is None or plan.hand_pose is None:
        return plan
    ac = mounted_arm_command(
        load_arm(req.arm), pose_out_to_matrix(plan.hand_pose), mounting_of(req.frames)
    )
    if ac.reachable:
        return plan
    note = (
        f"the arm {req.arm} cannot reach the hand pose or its approach "
        f"(IK {ac.ik.status}, position error {ac.ik.position_error:.3g} m)"
    )
    status = plan.status if plan.status in ARM_FAILED_STATUSES else "unreachable"
    message = "; ".join(m for m in (note, plan.message) if m)
    return plan.model_copy(update={"status": status, "message": message})


# --- analysis -------------------------------------------------------------------------------


def run_analysis(req: AnalysisRequest) -> Analysis:
    """Evaluate the grasp the request gives: by points, or by a hand's fingertips."""
    surface = surface_of(req.object)
    task = task_of(req.task, object_mass(req.object), req.gravity, req.grip)
    options = solver_options(req.options)
    fingers = [c.finger for c in req.contacts if c.finger is not None]
    if not fingers:
        points = np.array([c.position for c in req.contacts], dtype=float)
        result = analyze_points(
            surface,
            points,
            req.friction,
            task,
            force_limit=req.force_limit or 1.0,
            options=options,
            error_model=req.options.error_model,
            grip_limit=req.force_limit,
        )
    else:
        if req.hand is None or req.hand_pose is None:
            raise InvalidRequestError("contacts given by finger need 'hand' and 'hand_pose'")
        result = analyze_hand(
            surface,
            load_hand(req.hand),
            pose_to_matrix(req.hand_pose),
            req.joints,
            fingers,
            req.friction,
            task,
            capability=req.options.capability,
            options=options,
            error_model=req.options.error_model,
        )
    return analysis_out(result, options.solver)


# --- packets of a stored plan ---------------------------------------------------------------


@dataclass(frozen=True)
class Packets:
    """A stored plan's packets; with an arm also its command and the flange's approach pose
    T_base_flange at approach (what a VAL II program moves to first)."""

    commands: Commands
    arm: ArmCommand | None = None
    approach_flange: Array | None = None


def packets(
    plan: Plan,
    hand_commands: HandCommandOut | None,
    arm_name: str | None,
    frames: Frames | None = None,
) -> Packets:
    """The stored hand packets, and with an arm named the arm's for the stored hand pose in
    the request's ``frames`` (the arm is loaded first: an unknown one is a RobotModelError
    even when the plan has no hand pose). No arm: no arm packet."""
    arm = None if arm_name is None else load_arm(arm_name)
    if hand_commands is None or plan.hand_pose is None:
        return Packets(Commands(plan_id=plan.id, arm=None, hand=None))
    if arm is None:
        return Packets(Commands(plan_id=plan.id, arm=None, hand=hand_commands))
    mounting = mounting_of(frames)
    ac = mounted_arm_command(arm, pose_out_to_matrix(plan.hand_pose), mounting)
    # np.linalg.inv, not transforms.inverse: the VAL II text has always used it (they
    # differ in the signs of zeros only, which the program prints).
    return Packets(
        Commands(plan_id=plan.id, arm=arm_command_out(ac), hand=hand_commands),
        ac,
        ac.T_base_approach @ np.linalg.inv(mounting.T_flange_palm),
    )


def legacy_hand_commands(plan: Plan) -> HandCommandOut | None:
    """The hand packets of a plan stored before packets were kept beside plans, rebuilt from
    its wire form (joints by name, a null force as 0); new plans never come here."""
    from service.wire_packets import hand_commands_from_wire

    return hand_commands_from_wire(plan, null_force="zero")

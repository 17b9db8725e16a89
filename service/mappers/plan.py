"""Plans: the wire request to the domain PlanProblem (given the loaded hand and workspace
models), the domain GraspPlan to the wire Plan."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from robot_models.hand import Hand
from robot_models.surfaces import Surface
from robot_models.workspace import WorkspaceModel
from schemas import analysis as wire
from schemas import plan as wire_plan
from schemas.plan import PlanRequest
from service.mappers.analysis import contact_out, finger_out, forces_out, grip_of, metrics_out
from service.mappers.geometry import finite_or_none, matrix_to_pose, object_mass, pose_to_matrix
from solvers.programs.status import SolverOptions
from solvers.society.grasp_model import PlanSettings
from solvers.society.plan import GraspPlan, PlanProblem
from solvers.society.plan import TrajectoryStep as DomainStep


def plan_settings(req: PlanRequest, surface: Surface, hand: Hand | None) -> PlanSettings:
    """The request's options; an unset torque scale is the object's bounding radius [m], an
    unset force limit the hand's (1 without a hand) [N]: a limit the request sets bounds a
    hand's fingertips too."""
    o = req.options
    return PlanSettings(
        friction=req.friction,
        torque_scale=req.task.torque_scale or surface.bounding_radius,
        force_limit=o.force_limit,
        capability=o.capability,
        virtual_margin=o.virtual_margin,
        error_model=o.error_model,
        grip=grip_of(req.grip),
        grip_limit=o.force_limit if hand is None else None,
        options=SolverOptions(solver=o.solver),
    )


def plan_problem_of(
    req: PlanRequest,
    surface: Surface,
    hand: Hand | None,
    workspaces: Mapping[str, WorkspaceModel],
) -> PlanProblem:
    """The domain problem of a request, with its object's surface and the loaded models."""
    initial = req.initial.contacts
    uv = {k: (c.u, c.v) for k, c in initial.items() if c.u is not None and c.v is not None}
    pts = {k: np.array(c.position, float) for k, c in initial.items() if c.position is not None}
    pose = req.initial.hand_pose
    o = req.options
    return PlanProblem(
        surface=surface,
        fingers=tuple(req.fingers),
        stability=np.array(req.task.stability),
        anticipated=np.array(req.task.anticipated),
        task_frame=req.task.frame,
        mass=object_mass(req.object),
        gravity=None if req.gravity is None else np.array(req.gravity, dtype=float),
        hand=hand,
        workspaces=workspaces,
        fixed=frozenset(req.fixed_contacts),
        settings=plan_settings(req, surface, hand),
        hand_pose=None if pose is None else pose_to_matrix(pose),
        initial_uv=uv,
        initial_points=pts,
        max_iterations=o.max_iterations,
        deadline_s=o.deadline_s,
        hand_method=o.hand_method,
        initial_depth=o.initial_depth,
    )


def step_out(t: DomainStep) -> wire_plan.TrajectoryStep:
    return wire_plan.TrajectoryStep(
        iteration=t.iteration,
        agent=t.agent,
        task_error=finite_or_none(t.task_error),
        hand_pose=None if t.T_world_palm is None else matrix_to_pose(t.T_world_palm),
        contacts=[[float(x) for x in p] for p in t.sites],
        conditioning={
            k: wire_plan.TrajectoryConditioning(weight=w, index=i)
            for k, (w, i) in t.conditioning.items()
        },
    )


def plan_out(plan_id: str, req: PlanRequest, result: GraspPlan) -> wire_plan.Plan:
    T = result.state.T_world_palm
    return wire_plan.Plan(
        id=plan_id,
        status=result.status,
        message=result.message,
        hand=req.hand,
        hand_pose=None if T is None else matrix_to_pose(T),
        contacts=[contact_out(c) for c in result.evaluation.contacts],
        fingers=[finger_out(f) for f in result.evaluation.fingers],
        metrics=metrics_out(result.error, result.metrics),
        forces=forces_out(
            result.forces,
            result.evaluation.holds,
            result.grip,
            result.load,
            result.evaluation.pushes,
            result.evaluation.pushes_held,
            result.evaluation.push_fraction,
        ),
        clearance={k: float(v) for k, v in result.clearance.items()},
        trajectory=[step_out(t) for t in result.trajectory],
        iterations=result.iterations,
        solver=wire.SolverFigures(
            name=req.options.solver,
            solves=result.solves,
            solve_time_s=result.solve_time_s,
            total_time_s=result.total_time_s,
        ),
    )

"""The one place where wire types (schemas) meet domain objects (robot_models, solvers)."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np

from robot_models.registry import load_arm, load_hand
from robot_models.surfaces import Cylinder, Ellipsoid, RoundedBox, Sphere, Surface
from robot_models.transforms import matrix_to_quaternion, pose_matrix
from robot_models.workspace import BuildParameters, Progress, load_or_build
from schemas import analysis as wire
from schemas import plan as wire_plan
from schemas.commands import ArmCommandOut, Commands, FingerCommandOut, HandCommandOut
from schemas.common import Pose, PoseOut
from schemas.objects import BoxObject, CylinderObject, EllipsoidObject, ObjectModel, SphereObject
from schemas.plan import PlanRequest
from solvers.programs.status import SolverOptions
from solvers.society.analysis import Analysis, TaskSpec, analyze_hand, analyze_points
from solvers.society.commands import DEFAULT_MOUNT, arm_command, finger_command
from solvers.society.conditioning_agent import plan
from solvers.society.evaluation import ContactReport, FingerReport
from solvers.society.grasp_model import PlanSettings
from solvers.society.plan import GraspPlan, PlanProblem
from solvers.subproblems.metrics import GraspMetrics
from solvers.subproblems.task_error import TaskErrorResult


def pose_to_matrix(pose: Pose) -> np.ndarray:
    return pose_matrix(pose.position, pose.quaternion)


def matrix_to_pose(T: np.ndarray) -> PoseOut:
    return PoseOut(
        position=[float(x) for x in T[:3, 3]],
        quaternion=[float(x) for x in matrix_to_quaternion(T[:3, :3])],
        matrix=[float(x) for x in T.reshape(-1)],
    )


def surface_of(obj: ObjectModel) -> Surface:
    T = pose_to_matrix(obj.pose)
    if isinstance(obj, CylinderObject):
        return Cylinder(obj.radius, obj.height, pose=T)
    if isinstance(obj, SphereObject):
        return Sphere(obj.radius, pose=T)
    if isinstance(obj, EllipsoidObject):
        return Ellipsoid(obj.semi_axes, pose=T)
    if isinstance(obj, BoxObject):
        return RoundedBox(obj.half_extents, obj.edge_radius, pose=T)
    raise TypeError(f"unknown object model {type(obj).__name__}")


def task_of(task: wire.Task) -> TaskSpec:
    return TaskSpec(
        np.array(task.stability), np.array(task.anticipated), task.frame, task.torque_scale
    )


def run_analysis(req: wire.AnalysisRequest) -> wire.Analysis:
    surface = surface_of(req.object)
    task = task_of(req.task)
    options = SolverOptions(solver=req.options.solver)
    if req.contacts[0].finger is None:
        points = np.array([c.position for c in req.contacts], dtype=float)
        result = analyze_points(
            surface,
            points,
            req.friction,
            task,
            force_limit=req.force_limit or 1.0,
            options=options,
            error_model=req.options.error_model,
        )
    else:
        assert req.hand is not None and req.hand_pose is not None  # checked by the schema
        hand = load_hand(req.hand)
        result = analyze_hand(
            surface,
            hand,
            pose_to_matrix(req.hand_pose),
            req.joints,
            [c.finger for c in req.contacts if c.finger],
            req.friction,
            task,
            capability=req.options.capability,
            options=options,
            error_model=req.options.error_model,
        )
    return analysis_out(result, options.solver)


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _metrics_out(e: TaskErrorResult, m: GraspMetrics) -> wire.Metrics:
    return wire.Metrics(
        task_error=_num(e.error),
        error_vector=[_num(x) for x in e.error_vector],
        wrench_rank=m.wrench_rank,
        epsilon=m.epsilon,
        min_singular_value=m.min_singular_value,
        isotropy=m.isotropy,
        force_closure=m.force_closure,
    )


def analysis_out(a: Analysis, solver: str) -> wire.Analysis:
    e = a.error
    contacts = [_contact_report_out(c) for c in a.contacts]
    fingers = [_finger_report_out(f) for f in a.fingers]
    m = a.metrics
    return wire.Analysis(
        status=str(a.status),
        metrics=_metrics_out(e, m),
        contacts=contacts,
        fingers=fingers,
        forces=wire.Forces(
            status=str(a.forces.info.status), objective="min_internal", margin=_num(a.forces.margin)
        ),
        solver=wire.SolverFigures(
            name=solver, solves=a.solves, solve_time_s=a.solve_time_s, total_time_s=a.total_time_s
        ),
    )


# --- plans ----------------------------------------------------------------------------------


def plan_id(req: PlanRequest) -> str:
    """Deterministic: the same request gives the same id (and the same plan)."""
    return hashlib.sha256(req.model_dump_json().encode()).hexdigest()[:16]


def plan_problem(
    req: PlanRequest,
    cache_dir: Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> PlanProblem:
    surface = surface_of(req.object)
    hand = load_hand(req.hand) if req.hand is not None else None
    workspaces = {}
    if hand is not None:
        for f in req.fingers:
            hand.finger(f)
        workspaces = {f: load_or_build(hand, f, cache_dir, params, progress) for f in req.fingers}
    o = req.options
    torque_scale = req.task.torque_scale or surface.bounding_radius
    force_limit = o.force_limit or (hand.spec.force_limit if hand is not None else 1.0)
    settings = PlanSettings(
        friction=req.friction,
        torque_scale=torque_scale,
        force_limit=force_limit,
        capability=o.capability,
        virtual_margin=o.virtual_margin,
        error_model=o.error_model,
        options=SolverOptions(solver=o.solver),
    )
    uv = {
        k: (c.u, c.v)
        for k, c in req.initial.contacts.items()
        if c.u is not None and c.v is not None
    }
    pts = {
        k: np.array(c.position, float)
        for k, c in req.initial.contacts.items()
        if c.position is not None
    }
    return PlanProblem(
        surface=surface,
        fingers=tuple(req.fingers),
        stability=np.array(req.task.stability),
        anticipated=np.array(req.task.anticipated),
        task_frame=req.task.frame,
        hand=hand,
        workspaces=workspaces,
        fixed=frozenset(req.fixed_contacts),
        settings=settings,
        hand_pose=None if req.initial.hand_pose is None else pose_to_matrix(req.initial.hand_pose),
        initial_uv=uv,
        initial_points=pts,
        max_iterations=o.max_iterations,
        deadline_s=o.deadline_s,
        hand_method=o.hand_method,
        initial_depth=o.initial_depth,
    )


def run_plan(
    req: PlanRequest,
    cache_dir: Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> wire_plan.Plan:
    """The public entry point: a plan request in, the plan out (wire types). ``progress``
    hears of workspace-model builds (the first plan of a hand builds them)."""
    result = plan(plan_problem(req, cache_dir, params, progress))
    return plan_out(plan_id(req), req, result)


def _contact_report_out(c: ContactReport) -> wire.ContactOut:
    uv = None if c.point.uv is None else wire.SurfaceCoordinates(u=c.point.uv[0], v=c.point.uv[1])
    return wire.ContactOut(
        finger=c.finger,
        position=[float(x) for x in c.position],
        normal=[float(x) for x in c.normal],
        surface=uv,
        force=[_num(x) for x in c.force],
        gap=float(c.gap),
    )


def _finger_report_out(f: FingerReport) -> wire.FingerOut:
    return wire.FingerOut(
        name=f.name,
        joints=f.joints,
        conditioning=wire.ConditioningOut(
            weight=f.conditioning.weight,
            index=f.conditioning.index,
            singular_values=[float(s) for s in f.conditioning.singular_values],
        ),
    )


def plan_out(pid: str, req: PlanRequest, result: GraspPlan) -> wire_plan.Plan:
    state = result.state
    contacts = [_contact_report_out(c) for c in result.evaluation.contacts]
    fingers = [_finger_report_out(f) for f in result.evaluation.fingers]
    e, m = result.error, result.metrics
    traj = [
        wire_plan.TrajectoryStep(
            iteration=t.iteration,
            agent=t.agent,
            task_error=_num(t.task_error),
            hand_pose=None if t.T_world_palm is None else matrix_to_pose(t.T_world_palm),
            contacts=[[float(x) for x in p] for p in t.sites],
            conditioning={
                k: wire_plan.TrajectoryConditioning(weight=w, index=i)
                for k, (w, i) in t.conditioning.items()
            },
        )
        for t in result.trajectory
    ]
    return wire_plan.Plan(
        id=pid,
        status=result.status,
        message=result.message,
        hand=req.hand,
        hand_pose=None if state.T_world_palm is None else matrix_to_pose(state.T_world_palm),
        contacts=contacts,
        fingers=fingers,
        metrics=_metrics_out(e, m),
        clearance={k: float(v) for k, v in result.clearance.items()},
        trajectory=traj,
        iterations=result.iterations,
        solver=wire.SolverFigures(
            name=req.options.solver,
            solves=result.solves,
            solve_time_s=result.solve_time_s,
            total_time_s=result.total_time_s,
        ),
    )


# --- command packets ------------------------------------------------------------------------


def _flat(M: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(M).reshape(-1)]


def commands_out(
    plan_doc: wire_plan.Plan, arm_name: str | None, approach_distance: float = 0.05
) -> tuple[Commands, np.ndarray | None]:
    """The packets of a stored plan, and the flange's approach pose (for VAL II)."""
    if plan_doc.hand is None or plan_doc.hand_pose is None:
        return Commands(plan_id=plan_doc.id, arm=None, hand=None), None
    hand = load_hand(plan_doc.hand)
    T = np.array(plan_doc.hand_pose.matrix).reshape(4, 4)
    joints = {fo.name: fo.joints for fo in plan_doc.fingers}
    fingers = []
    for c in plan_doc.contacts:
        assert c.finger is not None
        f = hand.finger(c.finger)
        q = np.array([joints[c.finger][j] for j in f.joint_names])
        force = np.array([0.0 if x is None else x for x in c.force])
        fc = finger_command(hand, c.finger, q, T, c.position, c.normal, force)
        fingers.append(
            FingerCommandOut(
                name=fc.name,
                contact=[float(x) for x in fc.contact],
                phalange_orientation=_flat(fc.phalange_orientation),
                stiffness=_flat(fc.stiffness),
                force=[float(x) for x in fc.force],
                x_cmd=[float(x) for x in fc.x_cmd],
                joints=fc.joints,
            )
        )
    hand_out = HandCommandOut(name=hand.name, fingers=fingers)
    if arm_name is None:
        return Commands(plan_id=plan_doc.id, arm=None, hand=hand_out), None
    arm = load_arm(arm_name)
    ac = arm_command(arm, T, approach_distance=approach_distance)
    arm_out = ArmCommandOut(
        name=arm.name,
        hand_pose=matrix_to_pose(ac.T_base_palm),
        approach_pose=matrix_to_pose(ac.T_base_approach),
        flange_pose=matrix_to_pose(ac.T_base_flange),
        joints=ac.joints,
        approach_joints=ac.approach_joints,
        reachable=ac.reachable,
    )
    approach_flange = ac.T_base_approach @ np.linalg.inv(DEFAULT_MOUNT)
    return Commands(plan_id=plan_doc.id, arm=arm_out, hand=hand_out), approach_flange

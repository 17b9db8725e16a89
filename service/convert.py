"""The one place where wire types (schemas) meet domain objects (robot_models, solvers)."""

from __future__ import annotations

import math

import numpy as np

from robot_models.registry import load_hand
from robot_models.surfaces import Cylinder, Ellipsoid, RoundedBox, Sphere, Surface
from robot_models.transforms import matrix_to_quaternion, pose_matrix
from schemas import analysis as wire
from schemas.common import Pose, PoseOut
from schemas.objects import BoxObject, CylinderObject, EllipsoidObject, ObjectModel, SphereObject
from solvers.analysis import Analysis, TaskSpec, analyze_hand, analyze_points
from solvers.status import SolverOptions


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


def analysis_out(a: Analysis, solver: str) -> wire.Analysis:
    e = a.error
    contacts = []
    for c in a.contacts:
        uv = (
            None
            if c.point.uv is None
            else wire.SurfaceCoordinates(u=c.point.uv[0], v=c.point.uv[1])
        )
        contacts.append(
            wire.ContactOut(
                finger=c.finger,
                position=[float(x) for x in c.position],
                normal=[float(x) for x in c.normal],
                surface=uv,
                force=[_num(x) for x in c.force],
                gap=float(c.gap),
            )
        )
    fingers = [
        wire.FingerOut(
            name=f.name,
            joints=f.joints,
            conditioning=wire.ConditioningOut(
                weight=f.conditioning.weight,
                index=f.conditioning.index,
                singular_values=[float(s) for s in f.conditioning.singular_values],
            ),
        )
        for f in a.fingers
    ]
    m = a.metrics
    return wire.Analysis(
        status=str(a.status),
        metrics=wire.Metrics(
            task_error=_num(e.error),
            error_vector=[_num(x) for x in e.error_vector],
            wrench_rank=m.wrench_rank,
            epsilon=m.epsilon,
            min_singular_value=m.min_singular_value,
            isotropy=m.isotropy,
            force_closure=m.force_closure,
        ),
        contacts=contacts,
        fingers=fingers,
        forces=wire.Forces(
            status=str(a.forces.info.status), objective="min_internal", margin=_num(a.forces.margin)
        ),
        solver=wire.SolverFigures(
            name=solver, solves=a.solves, solve_time_s=a.solve_time_s, total_time_s=a.total_time_s
        ),
    )

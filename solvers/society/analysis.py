"""Analysis of a given grasp: contacts given by points (projected onto the object) or by a
hand's fingertips at a hand pose and joint configuration, evaluated against a task.

The result holds the metrics of the plan contract (task error and its vector, wrench rank,
epsilon, minimum singular value), the contacts as projected, the fingers' conditioning and
the grasp forces that balance the anticipated load, each solve's status folded into one.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.conditioning import Conditioning
from robot_models.contact import PointContact
from robot_models.hand import Hand
from robot_models.surfaces.base import Surface, SurfacePoint
from solvers.errors import SubproblemError
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.subproblems.capability import worst_status
from solvers.subproblems.contact_system import (
    ContactSystem,
    fingertip_system,
    from_contacts,
    nominal_sigma,
    normal_force_bound,
)
from solvers.subproblems.grasp_forces import GraspForceOptimization, GraspForces
from solvers.subproblems.metrics import GraspMetrics, grasp_metrics
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError, TaskErrorResult


@dataclass(frozen=True)
class TaskSpec:
    """Omega_R (6,), Omega_T (6,) in ``frame`` ("object" or "world"), torque scale [m]."""

    stability: Array
    anticipated: Array
    frame: str = "object"
    torque_scale: float | None = None


@dataclass(frozen=True)
class ContactReport:
    finger: str | None
    point: SurfacePoint  # object frame
    position: Array  # world [m]
    normal: Array  # world, outward
    force: Array  # world [N], applied by the finger to the object (NaN when unbalanced)
    gap: float  # [m] fingertip sphere to surface (0 for point contacts); < 0: penetrating


@dataclass(frozen=True)
class FingerReport:
    name: str
    joints: dict[str, float]
    conditioning: Conditioning
    tip_position: Array  # world [m]


@dataclass(frozen=True)
class Analysis:
    status: SolveStatus
    error: TaskErrorResult
    metrics: GraspMetrics
    forces: GraspForces
    contacts: tuple[ContactReport, ...]
    fingers: tuple[FingerReport, ...]
    solves: int
    solve_time_s: float
    total_time_s: float


def analyze_points(
    surface: Surface,
    points_world: ArrayLike,
    friction: float,
    task: TaskSpec,
    force_limit: float = 1.0,
    options: SolverOptions | None = None,
    error_model: str = "socp",
) -> Analysis:
    """Contacts at the projections of world points; each bounded by f_n <= force_limit."""
    P = np.atleast_2d(np.asarray(points_world, float))
    if P.shape[1] != 3 or len(P) == 0:
        raise SubproblemError("contact points must be an (n, 3) array with n >= 1")
    L = _torque_scale(surface, task)
    contacts = [PointContact(surface.project_world(x), friction, L) for x in P]
    A = np.stack([normal_force_bound(force_limit) for _ in contacts])
    system = from_contacts(contacts, "ellipsoid", A=A)
    reports_in = [(None, c, 0.0) for c in contacts]
    return _evaluate(surface, system, reports_in, (), task, options, error_model)


def analyze_hand(
    surface: Surface,
    hand: Hand,
    T_world_palm: ArrayLike,
    joints: Mapping[str, float],
    fingers: Sequence[str],
    friction: float,
    task: TaskSpec,
    capability: str = "ellipsoid",
    options: SolverOptions | None = None,
    error_model: str = "socp",
) -> Analysis:
    """Contacts where the named fingers' tips meet the object (closest surface points to the
    fingertip-sphere centres), each finger's capability set from its conditioning."""
    if not fingers:
        raise SubproblemError("name at least one finger")
    if len(set(fingers)) != len(fingers):
        raise SubproblemError("a finger may hold one contact only")
    T = np.asarray(T_world_palm, float)
    q_full = hand.configuration(joints)
    L = _torque_scale(surface, task)
    R_object_palm = surface.pose[:3, :3].T @ T[:3, :3]
    contacts, qs, reports_in, finger_reports = [], [], [], []
    for name in fingers:
        f = hand.finger(name)
        q = q_full[f.chain.q_indices]
        tip_world = T[:3, :3] @ f.fingertip(q) + T[:3, 3]
        c = PointContact(surface.project_world(tip_world), friction, L)
        contacts.append(c)
        qs.append(q)
        gap = surface.signed_distance(surface.to_object(tip_world)) - f.tip_radius
        reports_in.append((name, c, gap))
        finger_reports.append(
            FingerReport(name, hand.finger_joints(name, q), f.conditioning(q), tip_world)
        )
    fs = [hand.finger(n) for n in fingers]
    system = fingertip_system(
        contacts,
        fs,
        qs,
        R_object_palm,
        hand.spec.force_limit,
        [nominal_sigma(f) for f in fs],
        capability,
    )
    return _evaluate(surface, system, reports_in, tuple(finger_reports), task, options, error_model)


def _torque_scale(surface: Surface, task: TaskSpec) -> float:
    return float(task.torque_scale) if task.torque_scale else surface.bounding_radius


def _evaluate(
    surface: Surface,
    system: ContactSystem,
    reports_in: Sequence[tuple[str | None, PointContact, float]],
    fingers: tuple[FingerReport, ...],
    task: TaskSpec,
    options: SolverOptions | None,
    error_model: str,
) -> Analysis:
    t0 = time.perf_counter()
    R_world_object = surface.pose[:3, :3]
    world = task.frame == "world"
    if task.frame not in ("object", "world"):
        raise SubproblemError(f"task frame must be 'object' or 'world', got {task.frame!r}")
    R_ow = R_world_object.T if world else None
    tasks = task_set(task.stability, task.anticipated, R_object_world=R_ow)
    load = np.asarray(task.anticipated, float)
    if world:
        load = np.concatenate([R_world_object.T @ load[:3], R_world_object.T @ load[3:]])
    err = TaskError(system.shape_key, tasks.size, options, model=error_model).solve(system, tasks)
    metrics = grasp_metrics(system, options=options)
    forces = GraspForceOptimization(system.shape_key, "min_internal", options).solve(system, load)
    reports = []
    for (name, c, gap), f in zip(reports_in, forces.forces, strict=True):
        F_obj = c.force_frame @ f
        reports.append(
            ContactReport(
                finger=name,
                point=c.point,
                position=surface.to_world(c.point.position),
                normal=R_world_object @ c.point.normal,
                force=R_world_object @ F_obj,
                gap=gap,
            )
        )
    infos: list[SolveInfo] = [err.info, forces.info]
    status = worst_status([err.info])
    return Analysis(
        status=status,
        error=err,
        metrics=metrics,
        forces=forces,
        contacts=tuple(reports),
        fingers=fingers,
        solves=len(infos) + 1,
        solve_time_s=sum(i.solve_time_s for i in infos),
        total_time_s=time.perf_counter() - t0,
    )

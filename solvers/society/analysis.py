"""Analysis of a given grasp: contacts given by points (projected onto the object) or by a
hand's fingertips at a hand pose and joint configuration, evaluated against a task.

The result holds the metrics of the plan contract (task error and its vector, wrench rank,
epsilon, minimum singular value), the contacts as projected, the fingers' conditioning and
the grasp forces that balance the anticipated load, each solve's status folded into one.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.contact import PointContact
from robot_models.hand import Hand
from robot_models.surfaces.base import Surface
from solvers.errors import SubproblemError
from solvers.programs.status import SolverOptions, SolveStatus
from solvers.society.evaluation import (
    ContactReport,
    FingerReport,
    GripSpec,
    HandPlacement,
    evaluate,
    object_task,
)
from solvers.society.holding import free_grip_system, hand_grip_system
from solvers.subproblems.contact_system import (
    ContactSystem,
    fingertip_system,
    nominal_sigma,
    object_only_system,
)
from solvers.subproblems.grasp_forces import GraspForces
from solvers.subproblems.metrics import GraspMetrics
from solvers.subproblems.task_error import TaskErrorResult

__all__ = [
    "Analysis",
    "ContactReport",
    "FingerReport",
    "TaskSpec",
    "analyze_hand",
    "analyze_points",
]


@dataclass(frozen=True)
class TaskSpec:
    """Omega_R (6,), Omega_T (6,) in ``frame`` ("object" or "world"), torque scale [m]."""

    stability: Array
    anticipated: Array
    frame: str = "object"
    torque_scale: float | None = None
    mass: float | None = None  # [kg]: the grip forces also carry the object's weight
    gravity: Array | None = None  # [m/s^2] world frame; (0, 0, -9.81) with a mass
    grip: GripSpec = field(default_factory=GripSpec)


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
    holds: bool  # grip forces exist
    load: Array  # (6,) what the fingers exert on the object, object frame
    grip: GripSpec
    task_met: bool
    pushes: int = 0  # the push cases the grip was sized for
    pushes_held: bool = False  # the grip holds through every push
    push_fraction: float = 0.0  # of the asked push the grip is sized for


def analyze_points(
    surface: Surface,
    points_world: ArrayLike,
    friction: float,
    task: TaskSpec,
    force_limit: float = 1.0,
    options: SolverOptions | None = None,
    error_model: str = "socp",
    grip_limit: float | None = None,
) -> Analysis:
    """Contacts at the projections of world points; each bounded by f_n <= force_limit in
    the task error (the paper's unit normal force), and by ``grip_limit`` [N] in the grip
    forces (None: unbounded)."""
    P = np.atleast_2d(np.asarray(points_world, float))
    if P.shape[1] != 3 or len(P) == 0:
        raise SubproblemError("contact points must be an (n, 3) array with n >= 1")
    L = _torque_scale(surface, task)
    contacts = [PointContact(surface.project_world(x), friction, L) for x in P]
    system = object_only_system(contacts, force_limit)
    grip = free_grip_system(contacts, grip_limit)
    return _analysis(
        surface, contacts, [None] * len(contacts), system, grip, task, options, error_model
    )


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
    placement = HandPlacement(hand, T, {n: q_full[hand.finger(n).chain.q_indices] for n in fingers})
    contacts = [
        PointContact(surface.project_world(placement.tip_world(n)), friction, L) for n in fingers
    ]
    qs = [placement.q(n) for n in fingers]
    fs = [hand.finger(n) for n in fingers]
    refs = [nominal_sigma(f) for f in fs]
    f_max = hand.spec.force_limit
    system = fingertip_system(contacts, fs, qs, R_object_palm, f_max, refs, capability)
    grip = hand_grip_system(hand, contacts, fingers, qs, R_object_palm, f_max, refs)
    return _analysis(
        surface,
        contacts,
        list(fingers),
        system,
        grip,
        task,
        options,
        error_model,
        placement,
        fingers,
    )


def _torque_scale(surface: Surface, task: TaskSpec) -> float:
    return float(task.torque_scale) if task.torque_scale else surface.bounding_radius


def _analysis(
    surface: Surface,
    contacts: Sequence[PointContact],
    holders: Sequence[str | None],
    system: ContactSystem,
    grip_system: ContactSystem,
    task: TaskSpec,
    options: SolverOptions | None,
    error_model: str,
    hand: HandPlacement | None = None,
    report_fingers: Sequence[str] = (),
) -> Analysis:
    t0 = time.perf_counter()
    goal = object_task(
        task.stability,
        task.anticipated,
        task.frame,
        surface.pose[:3, :3],
        task.mass,
        task.gravity,
    )
    ev = evaluate(
        surface,
        contacts,
        holders,
        system,
        goal,
        options,
        error_model,
        hand,
        report_fingers,
        grip=task.grip,
        grip_system=grip_system,
    )
    return Analysis(
        status=ev.status,
        error=ev.error,
        metrics=ev.metrics,
        forces=ev.forces,
        contacts=ev.contacts,
        fingers=ev.fingers,
        solves=len(ev.infos) + 1,
        solve_time_s=sum(i.solve_time_s for i in ev.infos),
        total_time_s=time.perf_counter() - t0,
        holds=ev.holds,
        load=goal.load,
        grip=task.grip,
        task_met=ev.task_met,
        pushes=ev.pushes,
        pushes_held=ev.pushes_held,
        push_fraction=ev.push_fraction,
    )

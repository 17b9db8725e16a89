"""Analyses: the request's task and options in, the domain Analysis out; and the reports
(metrics, contacts, fingers) that plans share."""

from __future__ import annotations

import numpy as np

from schemas import analysis as wire
from service.mappers.geometry import finite_or_none
from solvers.programs.status import SolverOptions
from solvers.society.analysis import Analysis, TaskSpec
from solvers.society.evaluation import ContactReport, FingerReport, GripSpec
from solvers.subproblems.grasp_forces import GraspForces
from solvers.subproblems.metrics import GraspMetrics
from solvers.subproblems.task_error import TaskErrorResult


def grip_of(grip: wire.Grip) -> GripSpec:
    return GripSpec(grip.min_normal_force, grip.friction_safety, grip.push_acceleration)


def task_of(
    task: wire.Task,
    mass: float | None = None,
    gravity: list[float] | None = None,
    grip: wire.Grip | None = None,
) -> TaskSpec:
    """Omega_R, Omega_T, their frame and the torque scale [m] of a wire task; the object's
    mass [kg], gravity [m/s^2] and the grip."""
    return TaskSpec(
        np.array(task.stability),
        np.array(task.anticipated),
        task.frame,
        task.torque_scale,
        mass,
        None if gravity is None else np.array(gravity, dtype=float),
        grip_of(grip or wire.Grip()),
    )


def forces_out(
    forces: GraspForces,
    holds: bool,
    grip: GripSpec,
    load: np.ndarray,
    pushes: int = 0,
    pushes_held: bool = False,
    push_fraction: float = 0.0,
) -> wire.Forces:
    """The grip forces' figures; ``pushes_held`` is null where no push was asked."""
    return wire.Forces(
        status=str(forces.info.status),
        objective="grip",
        margin=finite_or_none(forces.margin) if holds else None,
        holds=holds,
        min_normal_force=grip.min_normal_force,
        friction_safety=grip.friction_safety,
        push_acceleration=grip.push_acceleration,
        pushes_held=bool(pushes_held) if pushes else None,
        push_sized=float(push_fraction * grip.push_acceleration) if pushes else None,
        load=[float(x) for x in load],
    )


def solver_options(options: wire.AnalysisOptions) -> SolverOptions:
    return SolverOptions(solver=options.solver)


def metrics_out(e: TaskErrorResult, m: GraspMetrics) -> wire.Metrics:
    return wire.Metrics(
        task_error=finite_or_none(e.error),
        error_vector=[finite_or_none(x) for x in e.error_vector],
        wrench_rank=m.wrench_rank,
        epsilon=m.epsilon,
        min_singular_value=m.min_singular_value,
        isotropy=m.isotropy,
        force_closure=m.force_closure,
    )


def contact_out(c: ContactReport) -> wire.ContactOut:
    """A world-frame contact report; a non-finite force component (unbalanced) is null."""
    uv = None if c.point.uv is None else wire.SurfaceCoordinates(u=c.point.uv[0], v=c.point.uv[1])
    return wire.ContactOut(
        finger=c.finger,
        position=[float(x) for x in c.position],
        normal=[float(x) for x in c.normal],
        surface=uv,
        force=[finite_or_none(x) for x in c.force],
        gap=float(c.gap),
        on_edge=bool(c.on_edge),
    )


def finger_out(f: FingerReport) -> wire.FingerOut:
    return wire.FingerOut(
        name=f.name,
        joints=f.joints,
        conditioning=wire.ConditioningOut(
            weight=f.conditioning.weight,
            index=f.conditioning.index,
            singular_values=[float(s) for s in f.conditioning.singular_values],
        ),
    )


def analysis_out(a: Analysis, solver: str) -> wire.Analysis:
    return wire.Analysis(
        status=str(a.status),
        metrics=metrics_out(a.error, a.metrics),
        contacts=[contact_out(c) for c in a.contacts],
        fingers=[finger_out(f) for f in a.fingers],
        forces=forces_out(
            a.forces, a.holds, a.grip, a.load, a.pushes, a.pushes_held, a.push_fraction
        ),
        solver=wire.SolverFigures(
            name=solver, solves=a.solves, solve_time_s=a.solve_time_s, total_time_s=a.total_time_s
        ),
    )

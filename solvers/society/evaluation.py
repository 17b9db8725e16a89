"""Evaluating a grasp: the one function that analyses and the Conditioning agent's final step
share. From a contact system and the task it gives the task error, the metrics (rank,
epsilon, singular values, force closure), the grasp forces that balance the anticipated load,
and the reports a caller shows: per contact its world-frame position, outward normal, force
and fingertip gap, per finger its joints, conditioning and fingertip position.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from robot_models.arrays import Array
from robot_models.conditioning import Conditioning
from robot_models.contact import PointContact
from robot_models.hand import Hand
from robot_models.surfaces.base import Surface, SurfacePoint
from solvers.errors import SubproblemError
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.subproblems.capability import worst_status
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.grasp_forces import GraspForceOptimization, GraspForces
from solvers.subproblems.metrics import GraspMetrics, grasp_metrics
from solvers.subproblems.task import TaskSet, task_set
from solvers.subproblems.task_error import TaskError, TaskErrorResult

TASK_FRAMES = ("object", "world")


@dataclass(frozen=True)
class ObjectTask:
    """The task in the object frame: the task set and the anticipated load Omega_T (6,)."""

    tasks: TaskSet
    load: Array


def object_task(
    stability: Array, anticipated: Array, frame: str, R_world_object: Array
) -> ObjectTask:
    """Omega_R, Omega_T given in ``frame`` ("object" or "world"), in the object frame."""
    if frame not in TASK_FRAMES:
        raise SubproblemError(f"task frame must be one of {TASK_FRAMES}, got {frame!r}")
    R_ow = R_world_object.T if frame == "world" else None
    tasks = task_set(stability, anticipated, R_object_world=R_ow)
    load = np.asarray(anticipated, float)
    if R_ow is not None:
        load = np.concatenate([R_ow @ load[:3], R_ow @ load[3:]])
    return ObjectTask(tasks, load)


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
    joints: dict[str, float]  # URDF joint name -> [rad] or [m]
    conditioning: Conditioning
    tip_position: Array  # world [m]


@dataclass(frozen=True)
class HandPlacement:
    """A hand at a pose with its fingers' joints: what the reports of a hand grasp need."""

    hand: Hand
    T_world_palm: Array
    joints: Mapping[str, Array]  # finger -> q; a finger not named sits at its nominal

    def tip_world(self, finger: str) -> Array:
        """The fingertip-sphere centre in the world [m]."""
        f = self.hand.finger(finger)
        T = self.T_world_palm
        return T[:3, :3] @ f.fingertip(self.q(finger)) + T[:3, 3]

    def q(self, finger: str) -> Array:
        f = self.hand.finger(finger)
        return self.joints.get(finger, f.nominal)

    def gap(self, surface: Surface, finger: str) -> float:
        """Fingertip sphere to the surface [m]; < 0 when it penetrates."""
        tip = self.tip_world(finger)
        return float(
            surface.signed_distance(surface.to_object(tip)) - self.hand.finger(finger).tip_radius
        )

    def report(self, finger: str) -> FingerReport:
        f = self.hand.finger(finger)
        q = self.q(finger)
        return FingerReport(
            finger, self.hand.finger_joints(finger, q), f.conditioning(q), self.tip_world(finger)
        )


@dataclass(frozen=True)
class Evaluation:
    status: SolveStatus  # the task error's
    error: TaskErrorResult
    metrics: GraspMetrics
    forces: GraspForces
    contacts: tuple[ContactReport, ...]
    fingers: tuple[FingerReport, ...]
    infos: tuple[SolveInfo, ...]  # the task error's and the grasp forces' solves


def evaluate(
    surface: Surface,
    contacts: Sequence[PointContact],
    holders: Sequence[str | None],
    system: ContactSystem,
    task: ObjectTask,
    options: SolverOptions | None = None,
    error_model: str = "socp",
    hand: HandPlacement | None = None,
    report_fingers: Sequence[str] = (),
    error: TaskErrorResult | None = None,
) -> Evaluation:
    """Evaluate the grasp of ``contacts`` (object frame), each held by the finger named in
    ``holders`` (None: a point contact). ``error``, when given, is the task error already
    known for this system (it is not solved again). With ``hand``, each held contact reports
    its fingertip gap, and every finger of ``report_fingers`` its joints and conditioning."""
    if len(holders) != len(contacts) or system.n != len(contacts):
        raise SubproblemError("one holder per contact, and a system of those contacts")
    if error is None:
        error = TaskError(system.shape_key, task.tasks.size, options, model=error_model).solve(
            system, task.tasks
        )
    metrics = grasp_metrics(system, options=options)
    forces = GraspForceOptimization(system.shape_key, "min_internal", options).solve(
        system, task.load
    )
    R_world_object = surface.pose[:3, :3]
    reports = []
    for name, c, f in zip(holders, contacts, forces.forces, strict=True):
        gap = hand.gap(surface, name) if hand is not None and name is not None else 0.0
        reports.append(
            ContactReport(
                finger=name,
                point=c.point,
                position=surface.to_world(c.point.position),
                normal=R_world_object @ c.point.normal,
                force=R_world_object @ (c.force_frame @ f),
                gap=gap,
            )
        )
    fingers = tuple(hand.report(n) for n in report_fingers) if hand is not None else ()
    return Evaluation(
        status=worst_status([error.info]),
        error=error,
        metrics=metrics,
        forces=forces,
        contacts=tuple(reports),
        fingers=fingers,
        infos=(error.info, forces.info),
    )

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
from solvers.society.edges import on_edge
from solvers.society.grip import GripSpec, grip_forces, push_loads
from solvers.subproblems.capability import worst_status
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.grasp_forces import GraspForces
from solvers.subproblems.metrics import GraspMetrics, grasp_metrics
from solvers.subproblems.task import TaskSet, task_set
from solvers.subproblems.task_error import TaskError, TaskErrorResult

TASK_FRAMES = ("object", "world")
STANDARD_GRAVITY = (0.0, 0.0, -9.81)  # [m/s^2] world frame, when a mass is given alone
TASK_TOLERANCE = 1e-3  # the task is met when ||E|| <= this fraction of ||T||


@dataclass(frozen=True)
class ObjectTask:
    """The task in the object frame: the task set, and the load (6,) the fingers must exert
    on the object (Omega_T plus what holds the object's weight), [N; N m / torque_scale]."""

    tasks: TaskSet
    load: Array
    stability: bool  # some Omega_R,i > 0: force closure meets the task
    mass: float | None = None  # [kg] the object's, when given (the grip's pushes scale by it)

    @property
    def size(self) -> float:
        """||T||: the norm of the whole task set."""
        return float(np.linalg.norm(self.tasks.wrenches))


def object_task(
    stability: Array,
    anticipated: Array,
    frame: str,
    R_world_object: Array,
    mass: float | None = None,
    gravity: Array | None = None,
) -> ObjectTask:
    """Omega_R, Omega_T given in ``frame`` ("object" or "world"), in the object frame. With
    a ``mass`` [kg] the load also carries the object's weight under ``gravity`` [m/s^2]
    (world frame, default (0, 0, -9.81)): the fingers exert -m g at its centre."""
    if frame not in TASK_FRAMES:
        raise SubproblemError(f"task frame must be one of {TASK_FRAMES}, got {frame!r}")
    R_ow = R_world_object.T if frame == "world" else None
    load_in_frame = np.array(anticipated, dtype=float)
    if mass is not None:
        if not (np.isfinite(mass) and mass >= 0):
            raise SubproblemError(f"a mass must be finite and >= 0 [kg], got {mass!r}")
        g = np.asarray(STANDARD_GRAVITY if gravity is None else gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise SubproblemError("gravity must be 3 finite numbers [m/s^2]")
        g_frame = g if frame == "world" else R_world_object.T @ g
        load_in_frame[:3] -= mass * g_frame
    tasks = task_set(stability, load_in_frame, R_object_world=R_ow)
    load = load_in_frame
    if R_ow is not None:
        load = np.concatenate([R_ow @ load[:3], R_ow @ load[3:]])
    return ObjectTask(tasks, load, bool(np.any(np.asarray(stability, float) > 0)), mass)


@dataclass(frozen=True)
class ContactReport:
    finger: str | None
    point: SurfacePoint  # object frame
    position: Array  # world [m]
    normal: Array  # world, outward
    force: Array  # world [N], applied by the finger to the object (NaN when unbalanced)
    gap: float  # [m] fingertip sphere to surface (0 for point contacts); < 0: penetrating
    on_edge: bool = False  # the site is on an edge of the object (``edges.on_edge``)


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
    forces: GraspForces  # the grip forces (objective ``grip``)
    contacts: tuple[ContactReport, ...]
    fingers: tuple[FingerReport, ...]
    infos: tuple[SolveInfo, ...]  # the task error's and every grip solve
    task_met: bool  # ||E|| within TASK_TOLERANCE of ||T||, or force closure for stability
    holds: bool  # grip forces exist: the load is carried with the grip's squeeze and safety
    pushes: int = 0  # the push cases the grip was sized for (0: no mass or no push)
    pushes_held: bool = False  # the grip also holds through every push (with pushes)
    push_fraction: float = 0.0  # of the asked push the grip is sized for

    @property
    def edge_sites(self) -> tuple[str, ...]:
        """The fingers whose site is on an edge of the object (``ContactReport.on_edge``)."""
        return tuple(c.finger for c in self.contacts if c.finger is not None and c.on_edge)

    @property
    def verdict(self) -> str:
        """Why the grasp is or is not good, in one line."""
        if not self.holds:
            return f"no grip forces hold the object ({self.forces.info.status})"
        if not self.task_met:
            return "the task is not met: this contact system does the best it can"
        if self.pushes and not self.pushes_held:
            return "the task is met and grip forces hold the load, but not through the push"
        if self.pushes:
            return "the task is met and grip forces hold the object through the pushes"
        return "the task is met and grip forces hold the object"


def within_tolerance(error: float, task: ObjectTask) -> bool:
    """Whether a task error [task units] is within ``TASK_TOLERANCE`` of ||T||."""
    return error <= TASK_TOLERANCE * task.size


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
    grip: GripSpec | None = None,
    grip_system: ContactSystem | None = None,
) -> Evaluation:
    """Evaluate the grasp of ``contacts`` (object frame), each held by the finger named in
    ``holders`` (None: a point contact). ``error``, when given, is the task error already
    known for this system (it is not solved again). With ``hand``, each held contact reports
    its fingertip gap, and every finger of ``report_fingers`` its joints and conditioning.
    The grip forces balance the task's load under ``grip`` (default ``GripSpec()``), within
    the capability sets of ``grip_system`` (the same contacts with physical force limits
    [N]; default ``system``)."""
    if len(holders) != len(contacts) or system.n != len(contacts):
        raise SubproblemError("one holder per contact, and a system of those contacts")
    if error is None:
        error = TaskError(system.shape_key, task.tasks.size, options, model=error_model).solve(
            system, task.tasks
        )
    metrics = grasp_metrics(system, options=options)
    grip = grip or GripSpec()
    held = system if grip_system is None else grip_system
    R_world_object = surface.pose[:3, :3]
    pushes = push_loads(task.mass, grip.push_acceleration, R_world_object)
    hand_model = None if hand is None else hand.hand
    sized = grip_forces(held, contacts, holders, hand_model, task.load, pushes, grip, options)
    forces = sized.forces
    met = error.info.status.usable and (
        within_tolerance(error.error, task) or (task.stability and metrics.force_closure)
    )
    holds = forces.info.status.usable
    # No grip forces: the contacts report none (a failed solve's iterate is no force).
    applied = forces.forces if holds else np.full((len(contacts), 3), np.nan)
    reports = []
    for name, c, f in zip(holders, contacts, applied, strict=True):
        gap = hand.gap(surface, name) if hand is not None and name is not None else 0.0
        reports.append(
            ContactReport(
                finger=name,
                point=c.point,
                position=surface.to_world(c.point.position),
                normal=R_world_object @ c.point.normal,
                force=R_world_object @ (c.force_frame @ f),
                gap=gap,
                on_edge=on_edge(surface, c.point),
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
        infos=(error.info, *sized.infos),
        task_met=bool(met),
        holds=holds,
        pushes=sized.pushes,
        pushes_held=sized.pushes_held,
        push_fraction=sized.push_fraction,
    )

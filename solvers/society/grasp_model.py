"""What the prerogatives share to evaluate a state: the task set and load, the plan settings,
the way the sites are held (``holding``: free sites, or a hand's fingertips) and the task-error
subproblem, built once per problem shape. It turns a GraspState into a ContactSystem and
evaluates the task error (retrying a numerical fault with the fallback solver, within what
is left of the plan's deadline). It counts every solve and the time spent inside the solvers.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from robot_models.arrays import Array
from robot_models.contact import PointContact
from robot_models.hand import Hand
from robot_models.workspace import WorkspaceModel
from solvers.programs.status import SolverOptions, SolveStatus
from solvers.society.counter import SolveCounter
from solvers.society.evaluation import GripSpec
from solvers.society.holding import FreeSites, HandSites, Holding
from solvers.society.state import GraspState
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.task import TaskSet
from solvers.subproblems.task_error import TaskError, TaskErrorResult

SCREEN_TOLERANCE = 1e-4  # ranking starts: 8 interior-point iterations instead of 12


@dataclass(frozen=True)
class PlanSettings:
    friction: float = 0.5
    torque_scale: float = 0.0508  # [m]
    # [N] the largest force per contact: a hand's fingertips (None: the hand's own limit),
    # a contact without a hand (None: 1, the paper's unit normal)
    force_limit: float | None = None
    capability: str = "ellipsoid"  # or "torque"
    virtual_margin: float = 0.003  # [m] the virtual object's extra radius
    error_model: str = "socp"
    grip: GripSpec = field(default_factory=GripSpec)
    grip_limit: float | None = None  # [N] grip force bound of a contact without a hand
    options: SolverOptions = field(default_factory=SolverOptions)
    # QPs through Clarabel too: OSQP is faster on the migration QP but was inaccurate on the
    # hand-step QP's coupled equality rows (docs/solvers.md).
    qp_options: SolverOptions = field(default_factory=SolverOptions)
    # The task error's second solver, used when the first reports a numerical fault
    # (error or inaccurate): SCS through cvxpy, a different algorithm (first-order).
    fallback: SolverOptions | None = field(
        default_factory=lambda: SolverOptions(solver="scs", backend="cvxpy", tolerance=1e-7)
    )


class GraspModel:
    def __init__(
        self,
        hand: Hand | None,
        workspaces: Mapping[str, WorkspaceModel],
        tasks: TaskSet,
        load: Array,
        settings: PlanSettings,
    ) -> None:
        self.tasks = tasks
        self.load = load
        self.settings = settings
        self.counter = SolveCounter()
        self.fallbacks = 0  # task-error solves retried with the fallback solver
        # The time.perf_counter() instant of the plan's deadline (None: none); the fallback
        # solve is limited to what is left of it, and not started once it has passed.
        self.deadline: float | None = None
        self._task_error: dict[tuple[object, ...], TaskError] = {}
        self.hand_sites: HandSites | None = None
        self.holding: Holding
        if hand is None:
            limit = 1.0 if settings.force_limit is None else settings.force_limit
            self.holding = FreeSites(limit, settings.grip_limit)
        else:
            self.hand_sites = HandSites(
                hand,
                workspaces,
                hand.spec.force_limit if settings.force_limit is None else settings.force_limit,
                settings.capability,
                settings.virtual_margin,
                settings.qp_options,
                self.counter,
            )
            self.holding = self.hand_sites

    # --- contacts and their system ------------------------------------------------------
    def contacts(self, state: GraspState) -> list[PointContact]:
        L, mu = self.settings.torque_scale, self.settings.friction
        return [PointContact(s.point, mu, L) for s in state.sites]

    def system(
        self, state: GraspState, contacts: list[PointContact] | None = None
    ) -> ContactSystem:
        return self.holding.system(
            state, contacts if contacts is not None else self.contacts(state)
        )

    def screen_error(self, state: GraspState) -> TaskErrorResult:
        """The task error to ``SCREEN_TOLERANCE`` (no fallback): enough to rank candidate
        states; the one kept is evaluated again by ``error``."""
        system = self.system(state)
        key = ("screen", *system.shape_key)
        if key not in self._task_error:
            options = replace(self.settings.options, tolerance=SCREEN_TOLERANCE)
            self._task_error[key] = TaskError(
                system.shape_key, self.tasks.size, options, model=self.settings.error_model
            )
        res = self._task_error[key].solve(system, self.tasks)
        self.counter.add(res.info)
        return res

    def error(self, state: GraspState) -> TaskErrorResult:
        system = self.system(state)
        key = system.shape_key
        if key not in self._task_error:
            self._task_error[key] = TaskError(
                key, self.tasks.size, self.settings.options, model=self.settings.error_model
            )
        res = self._task_error[key].solve(system, self.tasks)
        self.counter.add(res.info)
        fallback = self.settings.fallback
        left = None if self.deadline is None else self.deadline - time.perf_counter()
        if (
            res.info.status in (SolveStatus.ERROR, SolveStatus.INACCURATE)
            and fallback is not None
            and (left is None or left > 0)
        ):
            # A numerical fault: the same problem once more through the fallback solver.
            fkey = ("fallback", *key)
            if fkey not in self._task_error:
                self._task_error[fkey] = TaskError(
                    key, self.tasks.size, fallback, model=self.settings.error_model
                )
            second = self._task_error[fkey]
            if self.deadline is not None:  # this solve may take what is left of the deadline
                left = max(self.deadline - time.perf_counter(), 1e-3)
                limit = left if fallback.time_limit_s is None else min(left, fallback.time_limit_s)
                second.options = replace(fallback, time_limit_s=limit)
            again = second.solve(system, self.tasks)
            self.counter.add(again.info)
            self.fallbacks += 1
            if again.info.status.usable and (
                not res.info.status.usable or again.info.status == SolveStatus.OPTIMAL
            ):
                return again
        return res

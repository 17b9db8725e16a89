"""What the Conditioning agent is asked (a PlanProblem) and what it answers (a GraspPlan).

A GraspPlan is the domain plan: the final state, its evaluation (task error, metrics, grasp
forces, world-frame contact and finger reports), the trajectory of accepted steps and the
solver figures. The service's wire ``Plan`` is mapped from it field by field.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from robot_models.arrays import Array
from robot_models.hand import Hand
from robot_models.surfaces.base import Surface
from robot_models.workspace import WorkspaceModel
from solvers.society.evaluation import Evaluation, GripSpec
from solvers.society.grasp_model import PlanSettings
from solvers.society.state import GraspState
from solvers.subproblems.grasp_forces import GraspForces
from solvers.subproblems.metrics import GraspMetrics
from solvers.subproblems.task_error import TaskErrorResult

PlanStatus = Literal["met", "best_effort", "stalled", "deadline", "infeasible", "unreachable"]
"""How a plan ended (docs/planner.md):

* ``met``: the task is met (||E|| within ``TASK_TOLERANCE`` of ||T||, or force closure for a
  stability task) and grip forces hold the object (its weight and the anticipated load,
  every contact pressed with the grip's minimum normal force inside its safety cone);
* ``best_effort``: the prerogatives converged, but the task is not met or no grip forces
  exist: the best this contact system can do (the paper's Fig. 4);
* ``stalled``: ``max_iterations`` were used before the prerogatives converged;
* ``deadline``: ``deadline_s`` passed first;
* ``infeasible``: the task error cannot be evaluated;
* ``unreachable``: the fingers cannot reach the initial sites.
"""
Agent = Literal["initial", "object", "hand"]


@dataclass(frozen=True)
class PlanProblem:
    surface: Surface
    fingers: tuple[str, ...]  # site names: finger names, or labels without a hand
    stability: Array  # Omega_R (6,)
    anticipated: Array  # Omega_T (6,) [N, N m / torque_scale]
    task_frame: str = "object"
    mass: float | None = None  # [kg]: the grip also carries the object's weight
    gravity: Array | None = None  # [m/s^2] world frame; (0, 0, -9.81) with a mass
    hand: Hand | None = None
    workspaces: Mapping[str, WorkspaceModel] = field(default_factory=dict)
    fixed: frozenset[str] = frozenset()
    settings: PlanSettings = field(default_factory=PlanSettings)
    hand_pose: Array | None = None  # T_world_palm
    initial_uv: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    initial_points: Mapping[str, Array] = field(default_factory=dict)  # world [m]
    max_iterations: int = 300
    deadline_s: float = 10.0  # [s]
    hand_method: str = "gradient"  # or "virtual" (the paper's search), "qp"
    # automatic hand pose: 1 fingertips off the near side, 0 around; None searches a few
    initial_depth: float | None = None


@dataclass(frozen=True)
class TrajectoryStep:
    iteration: int
    agent: Agent
    task_error: float
    T_world_palm: Array | None
    sites: Array  # (n, 3) world [m]
    conditioning: dict[str, tuple[float, float]]  # finger -> (weight, index)


@dataclass(frozen=True)
class GraspPlan:
    status: PlanStatus
    state: GraspState
    evaluation: Evaluation
    trajectory: tuple[TrajectoryStep, ...]
    clearance: dict[str, float]  # finger or "palm" -> distance to the object [m]
    iterations: int
    solves: int
    solve_time_s: float  # [s] inside the solvers
    total_time_s: float  # [s]
    message: str = ""
    grip: GripSpec = field(default_factory=GripSpec)  # what the grip forces were asked
    load: Array = field(default_factory=lambda: np.zeros(6))  # what the fingers exert
    # fingers whose distal link is nearer the object than their fingertip (``clearance``)
    distal_first: tuple[str, ...] = ()

    @property
    def edge_sites(self) -> tuple[str, ...]:
        """The fingers whose site is on an edge of the object (``Evaluation.edge_sites``)."""
        return self.evaluation.edge_sites

    @property
    def error(self) -> TaskErrorResult:
        return self.evaluation.error

    @property
    def metrics(self) -> GraspMetrics:
        return self.evaluation.metrics

    @property
    def forces(self) -> GraspForces:
        return self.evaluation.forces

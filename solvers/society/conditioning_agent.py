"""The Conditioning agent (paper 2.2): position synthesis by the two prerogatives.

Policy, as the paper states it: comply with the Object's Prerogative whenever possible, and
compromise the hand's conditioning if necessary. Each iteration first lets the Object
Prerogative migrate the sites (a migration the hand can follow is always taken, whatever
it does to the fingers' conditioning); while the object is not yet satisfied the Hand
Prerogative also moves the hand frame up the fingers' manipulability fields. Once the
object is satisfied the task is submitted to the hand, whose virtual displacements lower
the task error until none does. The agents talk only through the shared state.

Ends: ``converged`` (both satisfied), ``stalled`` (``max_iterations`` used),
``deadline`` (``deadline_s`` passed), ``unreachable`` (the fingers cannot reach the initial
sites), ``infeasible`` (the task error cannot be evaluated). Deterministic: no step draws
random numbers, so a request gives the same plan every time.

Automatic initial state (when the request gives none): without a hand, n sites spread
evenly around the object's equator (its xy plane). With a hand and no hand pose, the palm
faces the object's -x side (palm x along the object's x, toward its centre; an arm whose
base lies on that side, as in the examples, reaches it), the object's z axis across the
fingers (palm y), and the object's centre sits beyond the fingers' mean nominal fingertip
by ``initial_depth`` times (the object's extent + the fingertip radius + the virtual
margin): at 1 (the default) the fingertips start just off its near side, at 0 the object's
centre is at their mean, so they start around it. Each site is then the surface point
nearest its finger's nominal fingertip; if a finger cannot reach its site, the hand is
brought closer in 5 mm steps (up to 4 cm).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from robot_models.arrays import Array
from robot_models.hand import Hand
from robot_models.surfaces.base import Surface
from robot_models.transforms import inverse
from robot_models.workspace import WorkspaceModel
from solvers.errors import SubproblemError
from solvers.society.clearance import HandClearance
from solvers.society.grasp_model import GraspModel, PlanSettings
from solvers.society.hand_prerogative import HandPrerogative
from solvers.society.object_prerogative import ObjectPrerogative
from solvers.society.state import GraspState, Site
from solvers.subproblems.grasp_forces import GraspForceOptimization, GraspForces
from solvers.subproblems.metrics import GraspMetrics, grasp_metrics
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskErrorResult

PlanStatus = Literal["converged", "stalled", "deadline", "infeasible", "unreachable"]
Agent = Literal["initial", "object", "hand"]


@dataclass(frozen=True)
class PlanProblem:
    surface: Surface
    fingers: tuple[str, ...]  # site names: finger names, or labels without a hand
    stability: Array
    anticipated: Array
    task_frame: str = "object"
    hand: Hand | None = None
    workspaces: Mapping[str, WorkspaceModel] = field(default_factory=dict)
    fixed: frozenset[str] = frozenset()
    settings: PlanSettings = field(default_factory=PlanSettings)
    hand_pose: Array | None = None  # T_world_palm
    initial_uv: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    initial_points: Mapping[str, Array] = field(default_factory=dict)  # world
    max_iterations: int = 300
    deadline_s: float = 10.0
    hand_method: str = "virtual"
    initial_depth: float = 1.0  # automatic hand pose: 1 fingertips off the near side, 0 around


@dataclass(frozen=True)
class TrajectoryStep:
    iteration: int
    agent: Agent
    task_error: float
    T_world_palm: Array | None
    sites: Array  # (n, 3) world
    conditioning: dict[str, tuple[float, float]]  # finger -> (weight, index)


@dataclass(frozen=True)
class Plan:
    status: PlanStatus
    state: GraspState
    error: TaskErrorResult
    metrics: GraspMetrics
    forces: GraspForces
    trajectory: tuple[TrajectoryStep, ...]
    clearance: dict[str, float]
    iterations: int
    solves: int
    solve_time_s: float
    total_time_s: float
    message: str = ""


_CLEARANCE: dict[str, HandClearance] = {}


def hand_clearance(hand: Hand) -> HandClearance:
    key = hand.digest + hand.name
    if key not in _CLEARANCE:
        _CLEARANCE[key] = HandClearance(hand)
    return _CLEARANCE[key]


def _auto_hand_pose(problem: PlanProblem, approach: float = 0.0) -> Array:
    hand, surface = problem.hand, problem.surface
    assert hand is not None
    tips = np.array([hand.finger(f).fingertip(hand.finger(f).nominal) for f in problem.fingers])
    mean = tips.mean(axis=0)
    near = surface.project(np.array([-10 * surface.bounding_radius, 0.0, 0.0]))
    extent = -float(near.position[0])  # the object's reach along its -x axis
    r = max(hand.finger(f).tip_radius for f in problem.fingers)
    depth = problem.initial_depth * (extent + r + problem.settings.virtual_margin)
    c = mean + np.array([depth - approach, 0.0, 0.0])
    T_palm_obj = np.eye(4)
    # object x -> palm x (the palm faces the object's -x side), object z -> palm y.
    T_palm_obj[:3, :3] = np.column_stack([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    T_palm_obj[:3, 3] = c
    return np.asarray(surface.pose @ inverse(T_palm_obj))


def initial_state(problem: PlanProblem, approach: float = 0.0) -> GraspState:
    """The starting state; ``approach`` [m] brings an automatic hand pose that much closer."""
    s = problem.surface
    n = len(problem.fingers)
    sites = []
    T = None
    if problem.hand is not None:
        T = (
            problem.hand_pose
            if problem.hand_pose is not None
            else _auto_hand_pose(problem, approach)
        )
    for k, name in enumerate(problem.fingers):
        if name in problem.initial_uv:
            sp = s.point_at(*problem.initial_uv[name])
        elif name in problem.initial_points:
            sp = s.project_world(problem.initial_points[name])
        elif problem.hand is not None and T is not None:
            f = problem.hand.finger(name)
            tip = T[:3, :3] @ f.fingertip(f.nominal) + T[:3, 3]
            sp = s.project_world(tip)
        else:
            a = 2 * np.pi * k / n
            sp = s.project(2 * s.bounding_radius * np.array([np.cos(a), np.sin(a), 0.0]))
        sites.append(Site(name, sp, name in problem.fixed))
    return GraspState(s, tuple(sites), T, {})


class ConditioningAgent:
    def __init__(self, problem: PlanProblem) -> None:
        if not problem.fingers:
            raise SubproblemError("a plan needs at least one site")
        if len(set(problem.fingers)) != len(problem.fingers):
            raise SubproblemError("each finger may hold one site only")
        unknown = set(problem.fixed) - set(problem.fingers)
        if unknown:
            raise SubproblemError(f"fixed_contacts names {sorted(unknown)}, not in fingers")
        if problem.hand is not None:
            for f in problem.fingers:
                problem.hand.finger(f)  # raises for an unknown finger
                if f not in problem.workspaces:
                    raise SubproblemError(f"no workspace model for finger {f!r}")
        self.problem = problem
        R_ow = problem.surface.pose[:3, :3].T if problem.task_frame == "world" else None
        self.tasks = task_set(problem.stability, problem.anticipated, R_object_world=R_ow)
        load = np.asarray(problem.anticipated, float)
        if R_ow is not None:
            load = np.concatenate([R_ow @ load[:3], R_ow @ load[3:]])
        self.load = load
        self.model = GraspModel(
            problem.hand, dict(problem.workspaces), self.tasks, load, problem.settings
        )
        self.clearance = hand_clearance(problem.hand) if problem.hand is not None else None
        self._floor = 0.0  # the least clearance allowed for the next state

    def _clear(self, state: GraspState) -> bool:
        if self.clearance is None:
            return True
        return self.clearance.minimum(state) >= self._floor - 1e-6

    def _record(self, it: int, agent: Agent, state: GraspState, err: float) -> TrajectoryStep:
        cond = {}
        if self.problem.hand is not None:
            for site in state.sites:
                c = self.problem.hand.finger(site.finger).conditioning(state.joints[site.finger])
                cond[site.finger] = (c.weight, c.index)
        sites = np.array([state.site_world(i)[0] for i in range(len(state.sites))])
        T = None if state.T_world_palm is None else state.T_world_palm.copy()
        return TrajectoryStep(it, agent, err, T, sites, cond)

    def run(self) -> Plan:
        t0 = time.perf_counter()
        p = self.problem
        model = self.model
        state = initial_state(p)
        if p.hand is not None:
            started = self._start()
            if started is None:
                assert state.T_world_palm is not None
                nominal = {name: f.nominal for name, f in p.hand.fingers.items()}
                stuck = state.with_hand(state.T_world_palm, nominal)
                return self._finish(
                    "unreachable",
                    stuck,
                    model.error(stuck),
                    [],
                    0,
                    t0,
                    "a finger cannot reach its initial site from the hand pose",
                )
            state = started
            self._floor = min(0.0, self.clearance.minimum(state)) if self.clearance else 0.0
        err = model.error(state)
        traj = [self._record(0, "initial", state, err.error)]
        if not err.info.status.usable:
            return self._finish(
                "infeasible", state, err, traj, 0, t0, f"task error solve: {err.info.status}"
            )
        obj = ObjectPrerogative(model)
        hand = HandPrerogative(model, self._clear, method=p.hand_method) if p.hand else None
        object_done = False
        status: PlanStatus = "stalled"
        it = 0
        for it in range(1, p.max_iterations + 1):
            if time.perf_counter() - t0 > p.deadline_s:
                status = "deadline"
                break
            if not object_done:
                step = obj.step(state, err)
                if step.accepted:
                    state, err = step.state, step.error
                    traj.append(self._record(it, "object", state, err.error))
                else:
                    object_done = True
                if hand is not None and not object_done:
                    move = hand.condition_step(state)
                    if move.accepted:
                        state = move.state
                        err = model.error(state)
                        traj.append(self._record(it, "hand", state, err.error))
                if not object_done:
                    self._update_floor(state)
                    continue
            if hand is None:
                status = "converged"
                break
            move = hand.task_step(state, err)
            if not move.accepted:
                # The task no longer cares: the hand takes its own prerogative, better
                # conditioning, as long as the task error does not grow.
                move = hand.condition_step(state, max_error=err.error)
            if not move.accepted:
                status = "converged"
                break
            state = move.state
            assert move.error is not None
            err = move.error
            self._update_floor(state)
            traj.append(self._record(it, "hand", state, err.error))
        return self._finish(status, state, err, traj, it, t0)

    def _start(self) -> GraspState | None:
        """The initial state with every finger on its site; an automatic hand pose is moved
        closer in 5 mm steps (up to 4 cm) until all fingers reach. Idle fingers (holding no
        site) are parked in whichever of nominal, fully extended, fully flexed (each also with
        the first joint at either limit) keeps them farthest from the object."""
        p = self.problem
        assert p.hand is not None
        offsets = [0.0] if p.hand_pose is not None else [0.005 * k for k in range(9)]
        for off in offsets:
            state = initial_state(p, off)
            assert state.T_world_palm is not None
            solved = self.model.solve_fingers(state, state.T_world_palm)
            if solved is not None:
                return self._park_idle(state.with_hand(state.T_world_palm, solved[0]))
        return None

    def _park_idle(self, state: GraspState) -> GraspState:
        p = self.problem
        assert p.hand is not None and state.T_world_palm is not None
        joints = dict(state.joints)
        for name, f in p.hand.fingers.items():
            if name in joints:
                continue
            best, best_c = f.nominal, -np.inf
            candidates = [f.nominal, f.lower, f.upper, 0.5 * (f.lower + f.nominal)]
            for a in (f.lower[0], f.upper[0]):  # the first joint (abduction) at its limits
                for rest in (f.lower, f.nominal, f.upper):
                    q = rest.copy()
                    q[0] = a
                    candidates.append(q)
            for q in candidates:
                trial = state.with_hand(state.T_world_palm, {**joints, name: q})
                c = (
                    self.clearance.clearances(trial).get(name, np.inf)
                    if self.clearance is not None
                    else 0.0
                )
                if c > best_c:
                    best, best_c = q, c
            joints[name] = np.array(best, dtype=float)
        return state.with_hand(state.T_world_palm, joints)

    def _update_floor(self, state: GraspState) -> None:
        if self.clearance is not None:
            self._floor = min(0.0, self.clearance.minimum(state))

    def _finish(
        self,
        status: PlanStatus,
        state: GraspState,
        err: TaskErrorResult,
        traj: Sequence[TrajectoryStep],
        it: int,
        t0: float,
        message: str = "",
    ) -> Plan:
        model = self.model
        system = model.system(state)
        metrics = grasp_metrics(system, options=model.settings.options)
        forces = GraspForceOptimization(
            system.shape_key, "min_internal", model.settings.options
        ).solve(system, self.load)
        model.counter.add(forces.info)
        clearance = (
            self.clearance.clearances(state) if self.clearance is not None and state.joints else {}
        )
        return Plan(
            status,
            state,
            err,
            metrics,
            forces,
            tuple(traj),
            clearance,
            it,
            model.counter.solves,
            model.counter.solve_time_s,
            time.perf_counter() - t0,
            message,
        )


def plan(problem: PlanProblem) -> Plan:
    """Synthesize contact and hand positions for the problem (the public entry point)."""
    return ConditioningAgent(problem).run()

"""The Conditioning agent (paper 2.2): position synthesis by the two prerogatives.

Policy, as the paper states it: comply with the Object's Prerogative whenever possible, and
compromise the hand's conditioning if necessary. Each iteration first lets the Object
Prerogative migrate the sites (a migration the hand can follow is always taken, whatever
it does to the fingers' conditioning); the object is satisfied when no migration lowers
the task error or the error is within the task tolerance (``evaluation.TASK_TOLERANCE``
of ||T||: the task is met, further migration would only chase rounding). While the object
is not yet satisfied the Hand Prerogative also moves the hand frame up the fingers'
manipulability fields. Once the object is satisfied the task is submitted to the hand,
whose virtual displacements lower the task error until none does. The agents talk only
through the shared state.

Ends: ``converged`` (both satisfied), ``stalled`` (``max_iterations`` used),
``deadline`` (``deadline_s`` passed), ``unreachable`` (the fingers cannot reach the initial
sites), ``infeasible`` (the task error cannot be evaluated). Deterministic: no step draws
random numbers, so a request gives the same plan every time. The starting state is
synthesized by ``initial_state``; the final one is evaluated by ``evaluation.evaluate``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from solvers.errors import SubproblemError
from solvers.society import plan_choice, starts
from solvers.society.clearance import hand_clearance
from solvers.society.evaluation import HandPlacement, evaluate, object_task, within_tolerance
from solvers.society.grasp_model import GraspModel
from solvers.society.hand_prerogative import HandPrerogative
from solvers.society.initial_state import initial_state
from solvers.society.object_prerogative import ObjectPrerogative
from solvers.society.plan import Agent, GraspPlan, PlanProblem, PlanStatus, TrajectoryStep
from solvers.society.starts import STARTS_KEPT, push_starts, ranked_starts
from solvers.society.state import GraspState
from solvers.subproblems.task_error import TaskErrorResult

DEADLINE_MESSAGE = "the deadline ({:g} s) passed after {} iterations: the state reached then"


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
        self.task = object_task(
            problem.stability,
            problem.anticipated,
            problem.task_frame,
            problem.surface.pose[:3, :3],
            problem.mass,
            problem.gravity,
        )
        self.tasks, self.load = self.task.tasks, self.task.load
        self.model = GraspModel(
            problem.hand, dict(problem.workspaces), self.tasks, self.load, problem.settings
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

    def run(self) -> GraspPlan:
        """Plan from the best few starts (``starts``: the first round by task error, then,
        when no plan holds through the pushes, a second round by the push held, going on
        past its first ``PUSH_STARTS_KEPT`` while none does) until one plan meets the task
        with a grip that holds through the pushes, by its fingertips, no site on an edge;
        keep the best plan: task met and held first, then held through the pushes (else the
        most of the push), then by the fingertips, then the fewest sites on an edge, then
        force closure, then the lowest task error (the earliest on ties)."""
        t0 = time.perf_counter()
        p, model = self.problem, self.model
        model.deadline = t0 + p.deadline_s
        if model.hand_sites is None:
            return self._plan_from(initial_state(p), t0)
        ranked = ranked_starts(p, model, self.clearance)
        if not ranked:
            state = initial_state(p)
            T = state.T_world_palm
            if T is None or p.hand is None:
                raise SubproblemError("a hand plan needs a hand pose")
            nominal = {name: f.nominal for name, f in p.hand.fingers.items()}
            stuck = state.with_hand(T, nominal)
            return self._finish(
                "unreachable",
                stuck,
                model.error(stuck),
                [],
                0,
                t0,
                "a finger cannot reach its initial site from the hand pose",
            )
        plans: list[GraspPlan] = []
        for _, start in ranked[:STARTS_KEPT]:
            plans.append(self._plan_from(start, t0))
            if plan_choice.done(plans[-1]):
                break  # a plan that meets the task and holds through the pushes
        in_time = time.perf_counter() - t0 < p.deadline_s
        if in_time and not plan_choice.done(plans[-1]) and plans[-1].evaluation.pushes:
            rest = ranked[STARTS_KEPT:]
            second = push_starts(p, model, self.clearance, self.task, rest)
            for k, start in enumerate(second):
                if k >= starts.PUSH_STARTS_KEPT and any(map(plan_choice.held, plans)):
                    break
                plans.append(self._plan_from(start, t0))
                if plan_choice.done(plans[-1]):
                    break
        # The kept plan reports the whole run: every start's solves and time, not only those
        # up to its own end.
        return replace(
            max(plans, key=plan_choice.quality),
            solves=model.counter.solves,
            solve_time_s=model.counter.solve_time_s,
            total_time_s=time.perf_counter() - t0,
        )

    def _plan_from(self, state: GraspState, t0: float) -> GraspPlan:
        """The two prerogatives from one start, until neither improves."""
        p, model = self.problem, self.model
        self._floor = 0.0
        if self.clearance is not None and state.joints:
            self._floor = min(0.0, self.clearance.minimum(state))
        err = model.error(state)
        traj = [self._record(0, "initial", state, err.error)]
        if not err.info.status.usable:
            return self._finish(
                "infeasible", state, err, traj, 0, t0, f"task error solve: {err.info.status}"
            )
        obj = ObjectPrerogative(model)
        sites = model.hand_sites
        hand = (
            HandPrerogative(model, sites, self._clear, method=p.hand_method)
            if sites is not None
            else None
        )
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
                    if within_tolerance(err.error, self.task):
                        object_done = True  # the task is met: the object is satisfied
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
                status = "best_effort"  # the verdict in _finish may make it "met"
                break
            move = hand.task_step(state, err)
            if not move.accepted:
                # The task no longer cares: the hand takes its own prerogative, better
                # conditioning, as long as the task error does not grow.
                move = hand.condition_step(state, max_error=err.error)
            if not move.accepted or move.error is None:
                status = "best_effort"  # the verdict in _finish may make it "met"
                break
            state = move.state
            err = move.error
            self._update_floor(state)
            traj.append(self._record(it, "hand", state, err.error))
            object_done = False  # the sites may migrate again from the hand's new reach
        return self._finish(status, state, err, traj, it, t0)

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
    ) -> GraspPlan:
        """The final state evaluated: metrics, grasp forces, contact and finger reports."""
        model, hand = self.model, self.problem.hand
        placement = None
        report: list[str] = []
        if hand is not None and state.T_world_palm is not None:
            placement = HandPlacement(hand, state.T_world_palm, state.joints)
            # Every finger: those holding a site first, then the idle ones where they are parked.
            held = [s.finger for s in state.sites]
            report = held + [n for n in hand.finger_names if n not in held]
        contacts = model.contacts(state)
        ev = evaluate(
            state.surface,
            contacts,
            [s.finger for s in state.sites],
            model.system(state, contacts),
            self.task,
            model.settings.options,
            model.settings.error_model,
            placement,
            report,
            error=err,
            grip=model.settings.grip,
            grip_system=model.holding.grip_system(state, contacts),
        )
        for info in ev.infos[1:]:  # the grip's solves (the task error is counted already)
            model.counter.add(info)
        if status in ("best_effort", "stalled") and ev.task_met and ev.holds:
            status = "met"
        if status == "deadline" and not message:
            message = DEADLINE_MESSAGE.format(self.problem.deadline_s, it)
        if status in ("best_effort", "stalled", "met", "deadline"):
            message = "; ".join(m for m in (message, ev.verdict) if m)
        clearance: dict[str, float] = {}
        distal: tuple[str, ...] = ()
        if self.clearance is not None and state.joints:
            clearance = self.clearance.clearances(state)
            gaps = {c.finger: c.gap for c in ev.contacts if c.finger is not None}
            distal = self.clearance.distal_first(state, gaps)
        if distal and status == "met":
            message += f"; the distal links of {', '.join(distal)} are nearer than their fingertips"
        edges = ev.edge_sites
        if edges and status == "met":
            message += f"; the sites of {', '.join(edges)} are on an edge of the object"
        return GraspPlan(
            status,
            state,
            ev,
            tuple(traj),
            clearance,
            it,
            model.counter.solves,
            model.counter.solve_time_s,
            time.perf_counter() - t0,
            message,
            model.settings.grip,
            self.task.load,
            distal,
        )


def plan(problem: PlanProblem) -> GraspPlan:
    """Synthesize contact and hand positions for the problem (the public entry point)."""
    return ConditioningAgent(problem).run()

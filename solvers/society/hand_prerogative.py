"""The Hand Prerogative agent (paper 2.2.5).

Before the Object Prerogative is satisfied it moves the hand frame along the workspace
models' manipulability gradient, toward configurations where all fingers are isotropically
conditioned (the hand-step QP on sum_i log f_i, the contacts held where they are); after,
it submits the task to the hand: the virtual displacement of the hand frame that lowers the
task error most is taken, until none does (the paper's method; ``method="qp"`` uses the
hand-step QP on a finite-difference model of the residuals instead). After every hand move
the fingers are re-solved onto their sites with the differential IK; a move they cannot
follow, or that drives the hand into the object, is refused.

A conditioning move is tried only when its linear model predicts at least half the least
gain ``min_gain``: on the grasp suite (every 4th seed-0 request, 711 moves tried) the
measured gain of sum_i log f_i never exceeded the linear prediction (at most 0.99 of it), and
the 372 moves predicted below ``min_gain`` were all refused. Skipping them saves their finger
IK, clearance and field evaluations (tests/test_hand_gradient.py checks the prediction).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robot_models.arrays import Array
from robot_models.transforms import twist_exp
from solvers.errors import SubproblemError
from solvers.society.grasp_model import GraspModel
from solvers.society.holding import HandSites
from solvers.society.state import GraspState
from solvers.subproblems.hand_gradient import twist_gradient
from solvers.subproblems.hand_step import (
    HandStep,
    conditioning_model,
    fingertip_motion,
    task_model,
    virtual_displacement_search,
)
from solvers.subproblems.reach import FingerReach
from solvers.subproblems.task_error import TaskErrorResult

Clearance = Callable[[GraspState], bool]


@dataclass(frozen=True)
class HandMove:
    state: GraspState
    error: TaskErrorResult | None
    accepted: bool


class HandPrerogative:
    def __init__(
        self,
        model: GraspModel,
        sites: HandSites,
        clear: Clearance | None = None,
        trust_v: float = 0.004,
        trust_w: float = 0.05,
        min_trust_v: float = 2.5e-4,
        method: str = "virtual",
        min_gain: float = 1e-2,
    ) -> None:
        self.model = model
        self.sites = sites
        self.clear = clear or (lambda s: True)
        self.trust_v, self.trust_w = trust_v, trust_w
        self.step_v, self.step_w = trust_v / 2, trust_w / 2
        self.min_trust_v = min_trust_v
        self.method = method
        self.min_gain = min_gain  # least relative error decrease a task step must bring
        self._qp: dict[tuple[int, ...], HandStep] = {}

    def _move(self, state: GraspState, xi: Array) -> GraspState | None:
        if state.T_world_palm is None:
            raise SubproblemError("the hand prerogative moves a hand pose")
        moved = self.sites.follow(state, state.T_world_palm @ twist_exp(xi))
        return moved if moved is not None and self.clear(moved) else None

    # --- before the object is satisfied: conditioning -----------------------------------
    def _fields(self, state: GraspState) -> tuple[Array, Array, Array]:
        hand = self.sites.hand
        pts, vals, grads = [], [], []
        for site in state.sites:
            tip = hand.finger(site.finger).fingertip(state.joints[site.finger])
            ws = self.sites.workspaces[site.finger]
            pts.append(tip)
            value, grad = ws.field_and_gradient(tip)
            vals.append(float(value[0]))
            grads.append(grad[0])
        return np.array(pts), np.array(vals), np.array(grads)

    def conditioning_score(self, state: GraspState) -> float:
        """sum_i log f_i: the workspace fields at the fingertips."""
        _, vals, _ = self._fields(state)
        return float(np.sum(np.log(np.maximum(vals, 1e-300))))

    def condition_step(self, state: GraspState, max_error: float | None = None) -> HandMove:
        """One move up the fields; with ``max_error`` only one that keeps the task error
        at or below it (the move's error is then returned too)."""
        model = self.model
        pts, vals, grads = self._fields(state)
        before = float(np.sum(np.log(np.maximum(vals, 1e-300))))
        reach = []
        for site, p in zip(state.sites, pts, strict=True):
            f = self.sites.hand.finger(site.finger)
            q = state.joints[site.finger]
            reach.append(FingerReach(f.jacobian(q), q, f.lower, f.upper, fingertip_motion(p)))
        dofs = tuple(r.dof for r in reach)
        if dofs not in self._qp:
            self._qp[dofs] = HandStep(dofs, model.settings.qp_options)
        qp = self._qp[dofs]
        tv, tw = self.trust_v, self.trust_w
        while tv >= self.min_trust_v:
            H, g = conditioning_model(pts, vals, grads, tv)
            res = qp.solve(H, g, reach, tv, tw)
            model.counter.add(res.info)
            # The fields' linear model -g.xi predicts the step's gain; a step it predicts to
            # gain less than half the least gain is not tried (no fingers moved): the model
            # has over-predicted every gain measured (module docstring).
            if res.info.status.usable and -float(g @ res.twist) >= 0.5 * self.min_gain:
                moved = self._move(state, res.twist)
                if moved is not None and self.conditioning_score(moved) > before + self.min_gain:
                    err = None
                    if max_error is not None:
                        err = model.error(moved)
                        # "Does not raise": within the solves' own accuracy (relative 1e-6).
                        if not (err.info.status.usable and err.error <= max_error * (1 + 1e-6)):
                            tv, tw = tv / 2, tw / 2
                            continue
                    self.trust_v, self.trust_w = min(tv * 1.5, 0.01), min(tw * 1.5, 0.1)
                    return HandMove(moved, err, True)
            tv, tw = tv / 2, tw / 2
        self.trust_v, self.trust_w = max(tv, self.min_trust_v), max(tw, 1e-3)
        return HandMove(state, None, False)

    # --- after: the task ----------------------------------------------------------------
    def task_step(self, state: GraspState, current: TaskErrorResult) -> HandMove:
        if self.method == "qp":
            return self._task_step_qp(state, current)
        if self.method == "gradient" and current.capability_duals:
            return self._task_step_gradient(state, current)
        tried: dict[bytes, tuple[GraspState, TaskErrorResult]] = {}

        def task_error(xi: Array) -> float:
            moved = self._move(state, xi)
            if moved is None:
                return np.inf
            err = self.model.error(moved)
            if not err.info.status.usable:
                return np.inf
            tried[xi.tobytes()] = (moved, err)
            return err.error

        while self.step_v >= self.min_trust_v:
            # Only a displacement lowering the error by min_gain of itself counts.
            xi, _ = virtual_displacement_search(
                task_error, current.error * (1 - self.min_gain), self.step_v, self.step_w
            )
            if xi is not None:
                moved, err = tried[xi.tobytes()]
                return HandMove(moved, err, True)
            self.step_v, self.step_w = self.step_v / 2, self.step_w / 2
        return HandMove(state, current, False)

    def _reach(self, state: GraspState) -> tuple[list[FingerReach], HandStep]:
        """Each site's finger reach (joints following the fingertip) and the hand-step QP."""
        reach = []
        for site in state.sites:
            f = self.sites.hand.finger(site.finger)
            q = state.joints[site.finger]
            tip, J = f.tip_and_jacobian(q)
            reach.append(FingerReach(J, q, f.lower, f.upper, fingertip_motion(tip)))
        dofs = tuple(r.dof for r in reach)
        if dofs not in self._qp:
            self._qp[dofs] = HandStep(dofs, self.model.settings.qp_options)
        return reach, self._qp[dofs]

    def _task_step_gradient(self, state: GraspState, current: TaskErrorResult) -> HandMove:
        """One hand-step QP from the analytic gradient g = d||E||/dxi (the SOCP's capability
        duals chained through the fingers' reach, ``hand_gradient``): the steepest descent
        in the trust region's scaled norm, H = ||D g|| D^-2 with D = diag(trust), within the
        fingers' joint limits; one task-error evaluation per step tried. The linear model
        bounds what a smaller step can win: when even this trust region predicts less than
        half the least gain, no step is tried."""
        model = self.model
        g = twist_gradient(current, self.sites.twist_derivative(state, model.contacts(state)))
        reach, qp = self._reach(state)
        target = current.error * (1 - self.min_gain)
        tv, tw = self.step_v * 2, self.step_w * 2
        while tv >= self.min_trust_v:
            D = np.array([tv] * 3 + [tw] * 3)
            predicted = float(np.linalg.norm(D * g))  # the linear decrease of the free step
            if predicted < 0.5 * self.min_gain * current.error:
                break
            res = qp.solve(predicted * np.diag(1 / D**2), g, reach, tv, tw)
            model.counter.add(res.info)
            if res.info.status.usable:
                moved = self._move(state, res.twist)
                if moved is not None:
                    err = model.error(moved)
                    if err.info.status.usable and err.error < target:
                        self.step_v, self.step_w = (
                            min(tv, self.trust_v) / 2,
                            min(tw, self.trust_w) / 2,
                        )
                        return HandMove(moved, err, True)
            tv, tw = tv / 2, tw / 2
        self.step_v, self.step_w = max(tv / 2, self.min_trust_v / 2), max(tw / 2, 1e-4)
        return HandMove(state, current, False)

    def _task_step_qp(self, state: GraspState, current: TaskErrorResult) -> HandMove:
        """Finite-difference Jacobian of the residuals w.r.t. the twist, then the QP."""
        h = np.array([1e-4] * 3 + [1e-3] * 3)
        E0 = current.residuals.reshape(-1)
        cols = []
        for k in range(6):
            xi = np.zeros(6)
            xi[k] = h[k]
            moved = self._move(state, xi)
            if moved is None:
                return HandMove(state, current, False)
            cols.append((self.model.error(moved).residuals.reshape(-1) - E0) / h[k])
        H, g = task_model(E0, np.array(cols).T)
        model = self.model
        reach, qp = self._reach(state)
        tv, tw = self.step_v * 2, self.step_w * 2
        while tv >= self.min_trust_v:
            res = qp.solve(H, g, reach, tv, tw)
            model.counter.add(res.info)
            if res.info.status.usable:
                moved = self._move(state, res.twist)
                if moved is not None:
                    err = model.error(moved)
                    if err.info.status.usable and err.error < current.error * (1 - self.min_gain):
                        return HandMove(moved, err, True)
            tv, tw = tv / 2, tw / 2
        return HandMove(state, current, False)

"""Differential inverse kinematics with joint limits: the QP of one iteration
(subproblem 5) and the iteration itself.

Each iteration solves

    minimize  ||J dq - e||^2 + lambda ||dq||^2 + w ||dq - dq_pref||^2
    s.t.      max(q_min - q, -step) <= dq <= min(q_max - q, step)

with e the task error, until ||e|| is below the tolerance (``run``). When the unconstrained
minimizer lies inside the bounds it is the QP's solution, taken without a solver call;
when it is not, the exact box QP by active sets (``box_qp``, KKT-checked), the QP solver
only when that does not settle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.memo import remember
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.qp import QuadraticProgram
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.subproblems.box_qp import box_qp, solve_positive_definite
from solvers.subproblems.subproblem import Subproblem

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp


CLOSED_FORM = SolveInfo(SolveStatus.OPTIMAL, "closed-form")
ACTIVE_SET = SolveInfo(SolveStatus.OPTIMAL, "active-set")


def _norm(x: Array) -> float:
    """||x|| of a vector, as ``np.linalg.norm`` computes it (sqrt of x.x), without its
    dispatch: the IK loop takes two per iteration."""
    return math.sqrt(float(x.dot(x)))


@dataclass(frozen=True, slots=True)
class IKStepData:
    """The inputs of one IK step, taken as given (the step is the planner's hot path)."""

    J: Array  # (task_dim, dof)
    e: Array  # (task_dim,) task error
    q: Array  # (dof,) [rad]
    lower: Array  # (dof,) [rad]
    upper: Array  # (dof,) [rad]
    max_step: float  # [rad]
    damping: float  # lambda
    pref: Array | None  # dq_pref (dof,) [rad], or none
    pref_weight: float  # w
    closed_form: bool  # try the unconstrained minimizer first (direct path)

    @property
    def weight(self) -> float:
        """w when there is a preference, else 0."""
        return self.pref_weight if self.pref is not None else 0.0


@dataclass(frozen=True)
class IKStepResult:
    x: Array  # (dof,) dq [rad]
    y: Array  # (dof,) duals of the bounds (OSQP's sign convention; 0 for a closed form)
    info: SolveInfo
    data: IKStepData


@dataclass(frozen=True)
class IKProgram:
    """The direct QP over dq: the block of its Hessian (the box rows are constant)."""

    program: QuadraticProgram
    P: int


@dataclass(frozen=True)
class IKForm:
    """The cvxpy form: ||J dq - e||^2 + lam ||dq||^2 + w ||dq||^2 - 2 (w dq_pref)' dq."""

    problem: cp.Problem
    dq: cp.Variable
    J: cp.Parameter
    e: cp.Parameter
    w_pref: cp.Parameter  # w * dq_pref, one parameter (DPP)
    w: cp.Parameter
    lam: cp.Parameter
    lo: cp.Parameter
    hi: cp.Parameter


class DifferentialIK(Subproblem[IKStepData, IKStepResult, IKProgram, IKForm]):
    """The per-iteration QP, built once per (dof, task dimension); ``step`` is its solve."""

    conic = False

    def __init__(self, dof: int, task_dim: int, options: SolverOptions | None = None) -> None:
        self.dof, self.task_dim = dof, task_dim
        self._eye = np.eye(dof)
        self._eye.setflags(write=False)
        self._damped: dict[float, Array] = {}
        super().__init__(options or SolverOptions(solver="osqp"))

    def validate(
        self,
        J: Array,
        e: Array,
        q: Array,
        lower: Array,
        upper: Array,
        max_step: float,
        damping: float,
        pref: Array | None = None,
        pref_weight: float = 0.0,
        closed_form: bool = True,
    ) -> IKStepData:
        """No checks: ``run`` builds every input (one step per IK iteration)."""
        return IKStepData(J, e, q, lower, upper, max_step, damping, pref, pref_weight, closed_form)

    def step(
        self,
        J: Array,
        e: Array,
        q: Array,
        lower: Array,
        upper: Array,
        max_step: float,
        damping: float,
        pref: Array | None = None,
        pref_weight: float = 0.0,
        closed_form: bool = True,
    ) -> IKStepResult:
        """One QP step. When the unconstrained minimizer (a damped least-squares step) lies
        inside the bounds it is the QP's solution: returned without a solver call."""
        return self.solve(J, e, q, lower, upper, max_step, damping, pref, pref_weight, closed_form)

    # --- direct path --------------------------------------------------------------------
    def build_direct(self) -> IKProgram:
        dof = self.dof
        qp = QuadraticProgram(dof)
        P = qp.p_block(0, 0, (dof, dof))
        r = qp.rows(dof)
        box = qp.a_block(r, 0, (dof, dof))
        qp.finalize()
        qp.set_a(box, np.eye(dof))
        return IKProgram(qp, P)

    def solve_direct(self, data: IKStepData) -> IKStepResult:
        x, y, info = self._solved(
            data.J,
            data.e,
            data.q,
            data.lower,
            data.upper,
            data.max_step,
            data.damping,
            data.pref,
            data.weight,
            data.closed_form,
        )
        return IKStepResult(x, y, info, data)

    def _solved(
        self,
        J: Array,
        e: Array,
        q: Array,
        lower: Array,
        upper: Array,
        max_step: float,
        damping: float,
        pref: Array | None,
        W: float,
        closed_form: bool,
    ) -> tuple[Array, Array, SolveInfo]:
        """The direct step (dq, bound duals, info): the closed form, else the active sets,
        else the QP solver. ``run`` calls it without the step's data objects."""
        lam = damping + W
        D = self._damped.get(lam)  # lam I, made once per value (a few per solver)
        if D is None:
            D = remember(self._damped, lam, lam * self._eye, 8)
        H = J.T @ J + D
        c = J.T @ e if pref is None else J.T @ e + W * pref
        lo = np.maximum(lower - q, -max_step)
        hi = np.minimum(upper - q, max_step)
        if closed_form:
            dq = (
                solve_positive_definite(H, c)
                if damping > 0
                else np.asarray(np.linalg.solve(H, c), dtype=np.float64)
            )
            if ((dq >= lo) & (dq <= hi)).all():
                return dq, np.zeros(self.dof), CLOSED_FORM
            exact = box_qp(H, c, lo, hi, x0=dq)
            if exact is not None:
                return exact[0], exact[1], ACTIVE_SET
        prog = self.program
        qp = prog.program
        qp.set_p(prog.P, 2 * H)
        qp.q[:] = -2 * c
        qp.l[:] = lo
        qp.u[:] = hi
        sol = qp.solve(self.options)
        return sol.x, sol.y, sol.info

    # --- cvxpy path ---------------------------------------------------------------------
    def formulate(self) -> IKForm:
        dq = cp.Variable(self.dof, name="dq")
        J = cp.Parameter((self.task_dim, self.dof), name="J")
        e = cp.Parameter(self.task_dim, name="e")
        wpref = cp.Parameter(self.dof, name="w_pref")  # w * dq_pref, one parameter (DPP)
        w = cp.Parameter(nonneg=True, name="w")
        lam = cp.Parameter(nonneg=True, name="lam")
        lo, hi = cp.Parameter(self.dof, name="lo"), cp.Parameter(self.dof, name="hi")
        obj = (
            cp.sum_squares(J @ dq - e)
            + lam * cp.sum_squares(dq)
            + w * cp.sum_squares(dq)
            - 2 * (wpref @ dq)
        )
        prob = cp.Problem(cp.Minimize(obj), [dq >= lo, dq <= hi])
        return IKForm(prob, dq, J, e, wpref, w, lam, lo, hi)

    def build_cvxpy(self) -> cp.Problem:
        """The same QP over cvxpy Parameters (DPP)."""
        return self.cvxpy_form.problem

    def assign(self, form: IKForm, data: IKStepData) -> cp.Problem:
        W, pref = data.weight, data.pref
        form.J.value, form.e.value = data.J, data.e
        form.w_pref.value = W * pref if pref is not None else np.zeros(self.dof)
        form.w.value, form.lam.value = W, data.damping
        form.lo.value = np.maximum(data.lower - data.q, -data.max_step)
        form.hi.value = np.minimum(data.upper - data.q, data.max_step)
        return form.problem

    def solve_cvxpy(self, data: IKStepData) -> IKStepResult:
        form = self.cvxpy_form
        info = solve_cvxpy(self.assign(form, data), self.options)
        x = (
            np.asarray(form.dq.value, float)
            if info.status.usable and form.dq.value is not None
            else np.full(self.dof, np.nan)
        )
        return IKStepResult(x, np.full(self.dof, np.nan), info, data)

    def run(
        self,
        q0: ArrayLike,
        lower: Array,
        upper: Array,
        evaluate: Callable[[Array], tuple[Array, Array]],
        tol: float,
        max_iterations: int,
        max_step: float,
        damping: float,
        preference: Callable[[Array, Array], Array] | None = None,
        pref_weight: float = 1.0,
        pref_iterations: int = 10,
    ) -> tuple[Array, Array, int, SolveInfo]:
        """Iterate the QP. The preference acts in the first ``pref_iterations`` only; pure
        tracking then removes the drift its (null-space, first-order) steps leave."""
        q = np.clip(np.asarray(q0, float), lower, upper)
        info = SolveInfo(SolveStatus.OPTIMAL, self.options.solver)
        e, J = evaluate(q)
        it = 0
        direct = self.direct
        for it in range(1, max_iterations + 1):
            pref = preference(q, J) if preference is not None and it <= pref_iterations else None
            if pref is not None and _norm(pref) < 1e-9:
                pref = None
            if _norm(e) <= tol and pref is None:
                break
            if direct:  # the step without its data objects (the planner's hot path)
                W = pref_weight if pref is not None else 0.0
                dq, _, info = self._solved(J, e, q, lower, upper, max_step, damping, pref, W, True)
            else:
                sol = self.step(J, e, q, lower, upper, max_step, damping, pref, pref_weight)
                dq, info = sol.x, sol.info
            if not info.status.usable:
                break
            q = np.minimum(np.maximum(q + dq, lower), upper)  # np.clip's values, cheaper
            e, J = evaluate(q)
            if pref is None and _norm(dq) < 1e-12:
                break  # stalled: a joint limit or a singularity holds the tip off target
        return q, e, it, info

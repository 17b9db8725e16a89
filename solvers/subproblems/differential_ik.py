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
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.qp import QuadraticProgram
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.subproblems.subproblem import Subproblem

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp


def _norm(x: Array) -> float:
    """||x|| of a vector, as ``np.linalg.norm`` computes it (sqrt of x.x), without its
    dispatch: the IK loop takes two per iteration."""
    return math.sqrt(float(x.dot(x)))


def box_qp(
    H: Array, c: Array, lo: Array, hi: Array, tol: float = 1e-12, x0: Array | None = None
) -> tuple[Array, Array] | None:
    """The exact minimizer of 1/2 x'Hx - c'x over lo <= x <= hi (H positive definite) by
    primal active sets, with its bound multipliers (x, y) (y > 0 at an upper bound, < 0 at a
    lower one, OSQP's convention); None when the KKT conditions are not met within a few
    passes (the caller then solves the QP). ``x0``: the unconstrained minimizer H^-1 c when
    the caller has it (the first pass's own solve, with no bound active)."""
    n = len(c)
    at_lo, at_hi = np.zeros(n, bool), np.zeros(n, bool)
    for k in range(2 * n + 2):
        free = ~(at_lo | at_hi)
        if k == 0 and x0 is not None:
            x = np.array(x0, dtype=float)
        else:
            x = np.where(at_lo, lo, np.where(at_hi, hi, 0.0))
            f = np.flatnonzero(free)
            if len(f):
                b = np.flatnonzero(~free)
                rhs = c[f] - H[f[:, None], b] @ x[b]
                x[f] = np.linalg.solve(H[f[:, None], f], rhs)
        below, above = free & (x < lo - tol), free & (x > hi + tol)
        if below.any() or above.any():
            at_lo |= below
            at_hi |= above
            continue
        y = c - H @ x  # -grad: must be <= 0 at a lower bound, >= 0 at an upper one
        bad = (at_lo & (y > tol)) | (at_hi & (y < -tol))
        if not bad.any():
            return np.clip(x, lo, hi), np.where(free, 0.0, y)
        worst = int(np.argmax(np.where(bad, np.abs(y), -1.0)))
        at_lo[worst] = at_hi[worst] = False
    return None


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
        J, e, q, pref = data.J, data.e, data.q, data.pref
        W = data.weight
        H = J.T @ J + (data.damping + W) * self._eye
        c = J.T @ e + (W * pref if pref is not None else 0.0)
        lo = np.maximum(data.lower - q, -data.max_step)
        hi = np.minimum(data.upper - q, data.max_step)
        if data.closed_form:
            dq = np.linalg.solve(H, c)
            if (dq >= lo).all() and (dq <= hi).all():
                return IKStepResult(
                    np.asarray(dq, dtype=np.float64),
                    np.zeros(self.dof),
                    SolveInfo(SolveStatus.OPTIMAL, "closed-form"),
                    data,
                )
            exact = box_qp(H, c, lo, hi, x0=np.asarray(dq, dtype=np.float64))
            if exact is not None:
                x, y = exact
                return IKStepResult(x, y, SolveInfo(SolveStatus.OPTIMAL, "active-set"), data)
        prog = self.program
        qp = prog.program
        qp.set_p(prog.P, 2 * H)
        qp.q[:] = -2 * c
        qp.l[:] = lo
        qp.u[:] = hi
        sol = qp.solve(self.options)
        return IKStepResult(sol.x, sol.y, sol.info, data)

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
        for it in range(1, max_iterations + 1):
            pref = preference(q, J) if preference is not None and it <= pref_iterations else None
            if pref is not None and _norm(pref) < 1e-9:
                pref = None
            if _norm(e) <= tol and pref is None:
                break
            sol = self.step(J, e, q, lower, upper, max_step, damping, pref, pref_weight)
            info = sol.info
            if not info.status.usable:
                break
            dq = sol.x
            q = np.clip(q + dq, lower, upper)
            e, J = evaluate(q)
            if pref is None and _norm(dq) < 1e-12:
                break  # stalled: a joint limit or a singularity holds the tip off target
        return q, e, it, info

"""Object-migration step (subproblem 3, QP; paper 2.2.4).

Tangent-plane steps delta_i = (delta_i1, delta_i2) [m] of the migrating contacts (along
their t1, t2) that minimize the linearized residual of the task error: holding each task
wrench's forces f^k fixed, moving contact i by delta_i changes e_k by
-sum_i sum_s delta_is (dG_is f_i^k): e_k + D_k delta with D_k = d e_k / d delta (6 x 2m)

    minimize  sum_k ||e_k + D_k delta||^2 + rho ||delta||^2 + eps ||dq||^2
    s.t.      |delta_is| <= trust,
              for a contact held by a finger: J dq = M delta_i, q_min <= q + dq <= q_max
              (and the workspace field's linearization above its floor).

Contacts without a finger (object-only requests) migrate freely within the trust region.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.qp import QuadraticProgram
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.reach import FingerReach, ReachParameters, ReachRows, cvxpy_reach
from solvers.subproblems.subproblem import Subproblem
from solvers.subproblems.task_error import TaskErrorResult

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp


@dataclass(frozen=True)
class MigrationData:
    """The checked inputs of one migration step."""

    residuals: Array  # (K, 6) e_k
    D: Array  # (K, 6, 2m) d e_k / d delta
    reach: tuple[FingerReach | None, ...]  # per migrating contact (None: no finger)
    trust: float  # [m] the box |delta_is| <= trust

    @property
    def K(self) -> int:
        return int(self.D.shape[0])


@dataclass(frozen=True)
class MigrationStep:
    steps: Array  # (m, 2) [m] along (t1, t2) of each migrating contact
    joint_steps: tuple[Array, ...]  # per migrating contact: dq (empty when no finger)
    predicted_error: float  # ||E|| of the linearized residual after the step
    info: SolveInfo
    data: MigrationData


def residual_jacobians(result: TaskErrorResult, dG: Array, migrating: Sequence[int]) -> Array:
    """D (K, 6, 2m): d e_k / d delta for the migrating contacts, forces held fixed."""
    cols = [-np.einsum("sjc,kc->kjs", dG[i], result.forces[:, i, :]) for i in migrating]
    return np.concatenate(cols, axis=2) if cols else np.zeros((result.residuals.shape[0], 6, 0))


@dataclass(frozen=True)
class MigrationProgram:
    """The direct QP over x = (delta, dq_1, ...): the block of the delta Hessian and each
    contact's reach rows (None for a free contact)."""

    program: QuadraticProgram
    P_delta: int
    reach: tuple[ReachRows | None, ...]


@dataclass(frozen=True)
class MigrationForm:
    """The cvxpy form for K task wrenches."""

    problem: cp.Problem
    delta: cp.Variable  # (2m,)
    D: list[cp.Parameter]  # K of (6, 2m)
    e: cp.Parameter  # (K, 6)
    trust: cp.Parameter
    dq: list[cp.Variable | None]
    reach: list[ReachParameters | None]


class MigrationForms:
    """The cvxpy forms, one per task-set size K (the residuals' row count), built on first
    use of that K."""

    def __init__(self, dofs: tuple[int, ...], damping: float, joint_damping: float) -> None:
        self.dofs, self.rho, self.eps = dofs, damping, joint_damping
        self._forms: dict[int, MigrationForm] = {}

    def for_tasks(self, K: int) -> MigrationForm:
        if K not in self._forms:
            self._forms[K] = self._formulate(K)
        return self._forms[K]

    def _formulate(self, K: int) -> MigrationForm:
        m = len(self.dofs)
        delta = cp.Variable(2 * m, name="delta")
        Dp = [cp.Parameter((6, 2 * m), name=f"D{k}") for k in range(K)]
        ep = cp.Parameter((K, 6), name="e")
        tr = cp.Parameter(nonneg=True, name="trust")
        dqs: list[cp.Variable | None] = []
        params: list[ReachParameters | None] = []
        cons = [cp.abs(delta) <= tr]
        for i, n in enumerate(self.dofs):
            dq, P = None, None
            if n:
                dq = cp.Variable(n, name=f"dq{i}")
                c, P = cvxpy_reach(delta[2 * i : 2 * i + 2], dq, n, 2, f"r{i}")
                cons += c
            dqs.append(dq)
            params.append(P)
        obj = sum(cp.sum_squares(ep[k] + Dp[k] @ delta) for k in range(K))
        obj += self.rho * cp.sum_squares(delta)
        obj += sum(self.eps * cp.sum_squares(d) for d in dqs if d is not None)
        return MigrationForm(cp.Problem(cp.Minimize(obj), cons), delta, Dp, ep, tr, dqs, params)


class ObjectMigration(Subproblem[MigrationData, MigrationStep, MigrationProgram, MigrationForms]):
    """Built once per (finger dofs of the migrating contacts), 0 for a free contact;
    ``solve(residuals, D, reach, trust)`` re-solves."""

    conic = False

    def __init__(
        self,
        dofs: Sequence[int],
        options: SolverOptions | None = None,
        damping: float = 1e-6,
        joint_damping: float = 1e-8,
    ) -> None:
        self.dofs = tuple(int(d) for d in dofs)
        self.m = len(self.dofs)
        if self.m == 0:
            raise SubproblemError("no contact migrates")
        self.rho, self.eps = float(damping), float(joint_damping)
        super().__init__(options or SolverOptions(solver="osqp"))

    def validate(
        self, residuals: Array, D: Array, reach: Sequence[FingerReach | None], trust: float
    ) -> MigrationData:
        e = np.asarray(residuals, float)
        D = np.asarray(D, float)
        if D.ndim != 3 or D.shape[1:] != (6, 2 * self.m) or e.shape != (D.shape[0], 6):
            raise SubproblemError("D must be (K, 6, 2m) and residuals (K, 6)")
        if len(reach) != self.m:
            raise SubproblemError("one reach entry (or None) per migrating contact")
        for r, n in zip(reach, self.dofs, strict=True):
            if (r is None) != (n == 0) or (r is not None and r.dof != n):
                raise SubproblemError("reach data do not match the problem's finger dofs")
        if not (np.all(np.isfinite(D)) and np.all(np.isfinite(e))):
            raise SubproblemError("migration data must be finite")
        if not (np.isfinite(trust) and trust > 0):
            raise SubproblemError("the trust region must be > 0")
        return MigrationData(e, D, tuple(reach), trust)

    # --- direct path --------------------------------------------------------------------
    def build_direct(self) -> MigrationProgram:
        m2 = 2 * self.m
        nq = sum(self.dofs)
        qp = QuadraticProgram(m2 + nq)
        P_delta = qp.p_block(0, 0, (m2, m2))
        P_joints = qp.p_block(m2, m2, (nq, nq)) if nq else None
        r = qp.rows(m2)
        box = qp.a_block(r, 0, (m2, m2))
        reach: list[ReachRows | None] = []
        col = m2
        for i, n in enumerate(self.dofs):
            if n:
                reach.append(ReachRows(qp, 2 * i, 2, col, n))
                col += n
            else:
                reach.append(None)
        qp.finalize()
        qp.set_a(box, np.eye(m2))  # constant blocks, written once
        if P_joints is not None:
            qp.set_p(P_joints, 2 * self.eps * np.eye(nq))
        return MigrationProgram(qp, P_delta, tuple(reach))

    def solve_direct(self, data: MigrationData) -> MigrationStep:
        prog = self.program
        qp, e, D, trust = prog.program, data.residuals, data.D, data.trust
        D2 = D.reshape(-1, 2 * self.m)  # stacked over the task wrenches
        H = 2 * (D2.T @ D2 + self.rho * np.eye(2 * self.m))
        qp.set_p(prog.P_delta, H)
        qp.q[:] = 0.0
        qp.q[: 2 * self.m] = 2 * (D2.T @ e.reshape(-1))
        qp.l[: 2 * self.m] = -trust
        qp.u[: 2 * self.m] = trust
        for rows, r in zip(prog.reach, data.reach, strict=True):
            if rows is not None and r is not None:
                rows.set(r)
        sol = qp.solve(self.options)
        return self._result(sol.x, data, sol.info)

    def _result(self, x: Array, data: MigrationData, info: SolveInfo) -> MigrationStep:
        delta = x[: 2 * self.m]
        off = 2 * self.m
        dq = []
        for n in self.dofs:
            dq.append(x[off : off + n])
            off += n
        e, D = data.residuals, data.D
        pred = float(np.linalg.norm(e + D @ delta)) if info.status.usable else np.nan
        return MigrationStep(delta.reshape(self.m, 2), tuple(dq), pred, info, data)

    # --- cvxpy path ---------------------------------------------------------------------
    def formulate(self) -> MigrationForms:
        return MigrationForms(self.dofs, self.rho, self.eps)

    def build_cvxpy(self, K: int) -> cp.Problem:
        """The cvxpy problem for K task wrenches, built once per K."""
        return self.cvxpy_form.for_tasks(K).problem

    def assign(self, form: MigrationForms, data: MigrationData) -> cp.Problem:
        return self._assign(form.for_tasks(data.K), data).problem

    def _assign(self, form: MigrationForm, data: MigrationData) -> MigrationForm:
        for k in range(data.K):
            form.D[k].value = data.D[k]
        form.e.value = data.residuals
        form.trust.value = data.trust
        for P, r in zip(form.reach, data.reach, strict=True):
            if P is not None and r is not None:
                P.assign(r)
        return form

    def solve_cvxpy(self, data: MigrationData) -> MigrationStep:
        form = self._assign(self.cvxpy_form.for_tasks(data.K), data)
        info = solve_cvxpy(form.problem, self.options)
        delta = form.delta
        if not info.status.usable or delta.value is None:
            x = np.full(2 * self.m + sum(self.dofs), np.nan)
        else:
            x = np.concatenate([delta.value, *[d.value for d in form.dq if d is not None]])
        return self._result(x, data, info)

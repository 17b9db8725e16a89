"""Object-migration step (subproblem 4, QP; paper 2.2.4).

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

import cvxpy as cp
import numpy as np

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.qp import QuadraticProgram
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.reach import FingerReach, ReachRows, assign_cvxpy_reach, cvxpy_reach
from solvers.subproblems.task_error import TaskErrorResult


@dataclass(frozen=True)
class MigrationStep:
    steps: Array  # (m, 2) [m] along (t1, t2) of each migrating contact
    joint_steps: tuple[Array, ...]  # per migrating contact: dq (empty when no finger)
    predicted_error: float  # ||E|| of the linearized residual after the step
    info: SolveInfo


def residual_jacobians(result: TaskErrorResult, dG: Array, migrating: Sequence[int]) -> Array:
    """D (K, 6, 2m): d e_k / d delta for the migrating contacts, forces held fixed."""
    cols = [-np.einsum("sjc,kc->kjs", dG[i], result.forces[:, i, :]) for i in migrating]
    return np.concatenate(cols, axis=2) if cols else np.zeros((result.residuals.shape[0], 6, 0))


class ObjectMigration:
    """Built once per (finger dofs of the migrating contacts), 0 for a free contact."""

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
        self.options = options or SolverOptions(solver="osqp")
        self.rho, self.eps = float(damping), float(joint_damping)
        self._qp: QuadraticProgram | None = None
        self._cvx: tuple | None = None

    def _build(self) -> QuadraticProgram:
        m2 = 2 * self.m
        nq = sum(self.dofs)
        qp = QuadraticProgram(m2 + nq)
        self._Pd = qp.p_block(0, 0, (m2, m2))
        self._Pq = qp.p_block(m2, m2, (nq, nq)) if nq else None
        r = qp.rows(m2)
        self._box = qp.a_block(r, 0, (m2, m2))
        self._reach: list[ReachRows | None] = []
        col = m2
        for i, n in enumerate(self.dofs):
            if n:
                self._reach.append(ReachRows(qp, 2 * i, 2, col, n))
                col += n
            else:
                self._reach.append(None)
        qp.finalize()
        qp.set_a(self._box, np.eye(m2))  # constant blocks, written once
        if self._Pq is not None:
            qp.set_p(self._Pq, 2 * self.eps * np.eye(nq))
        self._qp = qp
        return qp

    def _check(self, D: Array, e: Array, reach: Sequence[FingerReach | None]) -> None:
        if D.ndim != 3 or D.shape[1:] != (6, 2 * self.m) or e.shape != (D.shape[0], 6):
            raise SubproblemError("D must be (K, 6, 2m) and residuals (K, 6)")
        if len(reach) != self.m:
            raise SubproblemError("one reach entry (or None) per migrating contact")
        for r, n in zip(reach, self.dofs, strict=True):
            if (r is None) != (n == 0) or (r is not None and r.dof != n):
                raise SubproblemError("reach data do not match the problem's finger dofs")
        if not (np.all(np.isfinite(D)) and np.all(np.isfinite(e))):
            raise SubproblemError("migration data must be finite")

    def solve(
        self, residuals: Array, D: Array, reach: Sequence[FingerReach | None], trust: float
    ) -> MigrationStep:
        e = np.asarray(residuals, float)
        D = np.asarray(D, float)
        self._check(D, e, reach)
        if not (np.isfinite(trust) and trust > 0):
            raise SubproblemError("the trust region must be > 0")
        if not self.options.direct_qp:
            return self._solve_cvxpy(e, D, reach, trust)
        qp = self._qp or self._build()
        D2 = D.reshape(-1, 2 * self.m)  # stacked over the task wrenches
        H = 2 * (D2.T @ D2 + self.rho * np.eye(2 * self.m))
        qp.set_p(self._Pd, H)
        qp.q[:] = 0.0
        qp.q[: 2 * self.m] = 2 * (D2.T @ e.reshape(-1))
        qp.l[: 2 * self.m] = -trust
        qp.u[: 2 * self.m] = trust
        for rows, r in zip(self._reach, reach, strict=True):
            if rows is not None and r is not None:
                rows.set(r)
        sol = qp.solve(self.options)
        return self._result(sol.x, e, D, sol.info)

    def _result(self, x: Array, e: Array, D: Array, info: SolveInfo) -> MigrationStep:
        delta = x[: 2 * self.m]
        off = 2 * self.m
        dq = []
        for n in self.dofs:
            dq.append(x[off : off + n])
            off += n
        pred = float(np.linalg.norm(e + D @ delta)) if info.status.usable else np.nan
        return MigrationStep(delta.reshape(self.m, 2), tuple(dq), pred, info)

    def build_cvxpy(self, K: int) -> cp.Problem:
        """The cvxpy problem for K task wrenches, built once per K."""
        if self._cvx is None or self._cvx[0] != K:
            delta = cp.Variable(2 * self.m, name="delta")
            Dp = [cp.Parameter((6, 2 * self.m), name=f"D{k}") for k in range(K)]
            ep = cp.Parameter((K, 6), name="e")
            tr = cp.Parameter(nonneg=True, name="trust")
            dqs: list[cp.Variable | None] = []
            params: list[dict[str, cp.Parameter] | None] = []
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
            self._cvx = (K, cp.Problem(cp.Minimize(obj), cons), delta, Dp, ep, tr, dqs, params)
        return self._cvx[1]

    def _solve_cvxpy(
        self, e: Array, D: Array, reach: Sequence[FingerReach | None], trust: float
    ) -> MigrationStep:
        K = D.shape[0]
        prob = self.build_cvxpy(K)
        assert self._cvx is not None
        _, _, delta, Dp, ep, tr, dqs, params = self._cvx
        for k in range(K):
            Dp[k].value = D[k]
        ep.value = e
        tr.value = trust
        for P, r in zip(params, reach, strict=True):
            if P is not None and r is not None:
                assign_cvxpy_reach(P, r)
        info = solve_cvxpy(prob, self.options)
        if not info.status.usable or delta.value is None:
            x = np.full(2 * self.m + sum(self.dofs), np.nan)
        else:
            x = np.concatenate([delta.value, *[d.value for d in dqs if d is not None]])
        return self._result(x, e, D, info)

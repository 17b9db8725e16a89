"""Task error (subproblem 2, paper 2.2.3): how far the contact system falls short of the task.

Two error models:

* ``socp`` (default): for every wrench T_k of the task set, the residual of the best
  producible wrench, e_k = T_k - sum_i G_i f_i^k minimizing ||e_k|| over feasible forces; all
  T_k in one SOCP (separate forces per T_k). A tiny penalty ``regularization`` * sum f_n picks
  the least-squeezing forces among equally good ones, so forces (and gradients) are unique.
* ``paper``: the paper's E_k = T_k - sum_j mag_j b_j with b_j an orthonormal basis of the
  contact wrench space and mag_j = min(capability along b_j, projection of T_k on b_j),
  taken in the projection's sense.

Either way the residuals e_k (K, 6) give the error vector E_j = sqrt(sum_k e_kj^2) (the
deficiency per degree of freedom) and the task error ||E|| = sqrt(sum_k ||e_k||^2).

For the SOCP model the gradient of ||E|| with respect to each contact's position in its
tangent plane follows from the duals (envelope theorem): with z_k the dual of the k-th
residual cone's rows, d||e_k||/ds = z_k^T (dG_i/ds) f_i^k, and d||E||/ds =
sum_k (||e_k|| / ||E||) d||e_k||/ds.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.conic import ConicProgram
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.force_set import CvxpyForceSet, DirectForceSet
from solvers.subproblems.task import TaskSet

ERROR_MODELS = ("socp", "paper")


@dataclass(frozen=True)
class TaskErrorResult:
    error: float  # ||E||
    residuals: Array  # (K, 6) e_k
    forces: Array  # (K, n, 3) forces producing T_k - e_k
    duals: Array  # (K, 6) z_k (SOCP model; NaN for the paper's)
    objective: float  # sum_k ||e_k|| (+ the regularization), the SOCP's value
    info: SolveInfo
    model: str

    @property
    def error_vector(self) -> Array:
        """E (6,): E_j = sqrt(sum_k e_kj^2), the deficiency per degree of freedom."""
        return np.asarray(np.sqrt(np.sum(self.residuals**2, axis=0)))

    def gradient(self, dG: Array) -> Array:
        """d||E|| / ds (n, 2) from dG (n, 2, 6, 3): each contact's derivative wrench
        matrices along its two tangent directions (``PointContact.derivative_wrench_matrices``).
        Only for the SOCP model; zero when the error is zero."""
        if self.model != "socp":
            raise SubproblemError("the gradient is defined for the 'socp' error model")
        if self.error <= 0 or not np.all(np.isfinite(self.duals)):
            return np.zeros(dG.shape[:2])
        per_k = np.einsum("kj,nsjc,knc->kns", self.duals, dG, self.forces)  # d||e_k||/ds
        w = np.linalg.norm(self.residuals, axis=1) / self.error
        return np.asarray(np.einsum("k,kns->ns", w, per_k))


class TaskError:
    """Built once per (contact-system shape, task-set size); re-solved with new data."""

    def __init__(
        self,
        shape_key: tuple[object, ...],
        n_tasks: int,
        options: SolverOptions | None = None,
        model: str = "socp",
        regularization: float = 1e-7,
    ) -> None:
        if model not in ERROR_MODELS:
            raise SubproblemError(f"error model must be one of {ERROR_MODELS}, got {model!r}")
        if n_tasks < 1:
            raise SubproblemError("a task set needs at least one wrench")
        self.shape_key, self.K, self.model = shape_key, n_tasks, model
        self.options = options or SolverOptions()
        self.n = int(shape_key[0])  # type: ignore[call-overload]
        self.reg = float(regularization)
        self._direct: ConicProgram | None = None
        self._cvx: tuple[cp.Problem, CvxpyForceSet, cp.Parameter, list, list] | None = None
        self._capability: WrenchCapability | None = None

    # --- fast path ----------------------------------------------------------------------
    def _build_direct(self) -> None:
        n, K = self.n, self.K
        p = ConicProgram(K * 3 * n + K)
        self._rows, self._s_blocks, self._g_blocks = [], [], []
        for k in range(K):
            r = p.rows("soc", 7)
            self._rows.append(r)
            self._s_blocks.append(p.a_block(r, K * 3 * n + k, (1, 1)))
            self._g_blocks.append([p.a_block(r + 1, k * 3 * n + 3 * i, (6, 3)) for i in range(n)])
        self._force_sets = [DirectForceSet(p, k * 3 * n, self.shape_key) for k in range(K)]
        p.finalize()
        p.q[K * 3 * n :] = 1.0
        p.q[0 : K * 3 * n : 3] = self.reg  # every f_n
        self._direct = p

    def _solve_direct(self, system: ContactSystem, tasks: TaskSet) -> TaskErrorResult:
        if self._direct is None:
            self._build_direct()
        p = self._direct
        assert p is not None
        n, K = self.n, self.K
        for k in range(K):
            p.set_a(self._s_blocks[k], [[-1.0]])
            for i in range(n):
                p.set_a(self._g_blocks[k][i], system.G[i])
            r = self._rows[k]
            p.b[r] = 0.0
            p.b[r + 1 : r + 7] = tasks.wrenches[k]
            self._force_sets[k].set(system)
        sol = p.solve(self.options)
        forces = sol.x[: K * 3 * n].reshape(K, n, 3)
        duals = np.array([sol.z[r + 1 : r + 7] for r in self._rows])
        return self._result(system, tasks, forces, duals, sol.info.objective, sol.info)

    # --- cvxpy path ---------------------------------------------------------------------
    def build_cvxpy(self) -> cp.Problem:
        if self._cvx is None:
            fs = CvxpyForceSet(self.shape_key)
            T = cp.Parameter((self.K, 6), name="T")
            f = [[cp.Variable(3, name=f"f{k}_{i}") for i in range(self.n)] for k in range(self.K)]
            cons, terms = [], []
            for k in range(self.K):
                cons += fs.constraints(f[k])
                terms.append(cp.norm(T[k] - fs.wrench(f[k]), 2))
                terms += [self.reg * fk[0] for fk in f[k]]
            self._cvx = (cp.Problem(cp.Minimize(cp.sum(cp.hstack(terms))), cons), fs, T, f, cons)
        return self._cvx[0]

    def _solve_cvxpy(self, system: ContactSystem, tasks: TaskSet) -> TaskErrorResult:
        prob = self.build_cvxpy()
        assert self._cvx is not None
        _, fs, T, f, _ = self._cvx
        fs.assign(system)
        T.value = tasks.wrenches
        info = solve_cvxpy(prob, self.options)
        if not info.status.usable or f[0][0].value is None:
            nan = np.full((self.K, self.n, 3), np.nan)
            return self._result(system, tasks, nan, np.full((self.K, 6), np.nan), np.nan, info)
        forces = np.array([[fi.value for fi in fk] for fk in f])
        return self._result(
            system, tasks, forces, np.full((self.K, 6), np.nan), info.objective, info
        )

    # --- the paper's model --------------------------------------------------------------
    def _solve_paper(self, system: ContactSystem, tasks: TaskSet) -> TaskErrorResult:
        if self._capability is None:
            self._capability = WrenchCapability(self.shape_key, self.options)
        bc = self._capability.along_basis(system)
        from solvers.subproblems.capability import worst_status

        status = worst_status(bc.infos)
        proj = tasks.wrenches @ bc.basis  # (K, r)
        cap = np.where(proj >= 0, bc.plus, bc.minus)
        mag = np.sign(proj) * np.minimum(cap, np.abs(proj))
        residuals = tasks.wrenches - mag @ bc.basis.T
        err = float(np.linalg.norm(residuals))
        info = SolveInfo(
            status,
            self.options.solver,
            sum(i.iterations for i in bc.infos),
            sum(i.solve_time_s for i in bc.infos),
            err,
            "paper model",
        )
        K = self.K
        return TaskErrorResult(
            err,
            residuals,
            np.full((K, self.n, 3), np.nan),
            np.full((K, 6), np.nan),
            err,
            info,
            "paper",
        )

    # --- API ----------------------------------------------------------------------------
    def _result(
        self,
        system: ContactSystem,
        tasks: TaskSet,
        forces: Array,
        duals: Array,
        objective: float,
        info: SolveInfo,
    ) -> TaskErrorResult:
        if info.status.usable:
            residuals = tasks.wrenches - np.einsum("nij,knj->ki", system.G, forces)
        else:
            residuals = np.full((self.K, 6), np.nan)
        return TaskErrorResult(
            float(np.linalg.norm(residuals)),
            residuals,
            forces,
            duals,
            float(objective),
            info,
            "socp",
        )

    def solve(self, system: ContactSystem, tasks: TaskSet) -> TaskErrorResult:
        if system.shape_key != self.shape_key:
            raise SubproblemError(f"system shape {system.shape_key} != {self.shape_key}")
        if tasks.size != self.K:
            raise SubproblemError(f"task set has {tasks.size} wrenches, problem {self.K}")
        if self.model == "paper":
            return self._solve_paper(system, tasks)
        if self.options.direct:
            return self._solve_direct(system, tasks)
        return self._solve_cvxpy(system, tasks)

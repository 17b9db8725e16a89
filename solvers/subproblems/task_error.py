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

For the SOCP model the gradient of ||E|| in each contact's tangent plane follows from the
duals (envelope theorem): with z_k the dual of the k-th residual cone's rows, d||e_k||/ds =
z_k^T (dG_i/ds) f_i^k and d||E||/ds = sum_k (||e_k|| / ||E||) d||e_k||/ds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.conic import ConicProgram, ConicSolution
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.status import SolveInfo, SolverOptions, worst_status
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.contact_system import ContactSystem, as_shape_key
from solvers.subproblems.force_set import CvxpyForceSet, DirectForceSet
from solvers.subproblems.subproblem import Subproblem
from solvers.subproblems.task import TaskSet
from solvers.subproblems.task_error_scatter import TaskErrorScatter

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp

ERROR_MODELS = ("socp", "paper")


@dataclass(frozen=True)
class TaskErrorData:
    """The checked inputs of one task-error solve."""

    system: ContactSystem
    tasks: TaskSet


@dataclass(frozen=True)
class TaskErrorResult:
    error: float  # ||E||
    residuals: Array  # (K, 6) e_k
    forces: Array  # (K, n, 3) forces producing T_k - e_k
    duals: Array  # (K, 6) z_k (SOCP model; NaN for the paper's)
    objective: float  # sum_k ||e_k|| (+ the regularization), the SOCP's value
    info: SolveInfo
    model: str
    data: TaskErrorData
    # [k][i]: the duals of contact i's capability rows in task wrench k's block (the SOCP
    # model's direct path; empty otherwise): what hand_gradient chains to the hand twist.
    capability_duals: tuple[tuple[Array, ...], ...] = ()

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


@dataclass(frozen=True)
class TaskErrorProgram:
    """The direct SOCP over x = (f^1, ..., f^K, s_1, ..., s_K): per task wrench k its
    cone's first row, the block of -1 on s_k, the blocks of G_i, and its force set."""

    program: ConicProgram
    rows: tuple[int, ...]
    s_blocks: tuple[int, ...]
    g_blocks: tuple[tuple[int, ...], ...]
    force_sets: tuple[DirectForceSet, ...]
    scatter: TaskErrorScatter | None = None  # ellipsoid sets: all data in one write


@dataclass(frozen=True)
class TaskErrorForm:
    """The cvxpy form: minimize sum_k ||T_k - sum_i G_i f_i^k|| + reg sum f_n."""

    problem: cp.Problem
    forces: CvxpyForceSet
    T: cp.Parameter  # (K, 6)
    f: list[list[cp.Variable]]  # [k][i] (3,)
    constraints: list[cp.Constraint]


class TaskError(Subproblem[TaskErrorData, TaskErrorResult, TaskErrorProgram, TaskErrorForm]):
    """Built once per (contact-system shape, task-set size); ``solve(system, tasks)``
    re-solves with new data. The paper's model runs WrenchCapability along the basis."""

    conic = True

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
        self.shape_key, self.K, self.model = as_shape_key(shape_key), n_tasks, model
        self.n = self.shape_key.n
        self.reg = float(regularization)
        self._capability: WrenchCapability | None = None
        super().__init__(options or SolverOptions())

    def prepare(self) -> None:
        """The SOCP model builds its selected form; the paper's model its capability."""
        if self.model == "paper":
            self._capability = WrenchCapability(self.shape_key, self.options)
        else:
            super().prepare()

    def validate(self, system: ContactSystem, tasks: TaskSet) -> TaskErrorData:
        if system.shape_key != self.shape_key:
            raise SubproblemError(f"system shape {system.shape_key} != {self.shape_key}")
        if tasks.size != self.K:
            raise SubproblemError(f"task set has {tasks.size} wrenches, problem {self.K}")
        return TaskErrorData(system, tasks)

    def inspect(self, data: TaskErrorData) -> cp.Problem:
        if self._capability is not None:
            raise SubproblemError(
                "the paper model is 2r capability solves: inspect them with WrenchCapability"
            )
        return super().inspect(data)

    # --- direct path --------------------------------------------------------------------
    def build_direct(self) -> TaskErrorProgram:
        n, K = self.n, self.K
        p = ConicProgram(K * 3 * n + K)
        rows, s_blocks, g_blocks = [], [], []
        for k in range(K):
            r = p.rows("soc", 7)
            rows.append(r)
            s_blocks.append(p.a_block(r, K * 3 * n + k, (1, 1)))
            g_blocks.append(tuple(p.a_block(r + 1, k * 3 * n + 3 * i, (6, 3)) for i in range(n)))
        force_sets = tuple(DirectForceSet(p, k * 3 * n, self.shape_key) for k in range(K))
        p.finalize()
        scatter = None
        if self.shape_key.kind == "ellipsoid":
            scatter = TaskErrorScatter.of(p, s_blocks, g_blocks, force_sets, rows)
        p.q[K * 3 * n :] = 1.0
        p.q[0 : K * 3 * n : 3] = self.reg  # every f_n
        prog = TaskErrorProgram(p, tuple(rows), tuple(s_blocks), tuple(g_blocks), force_sets)
        return replace(prog, scatter=scatter)

    def solve_direct(self, data: TaskErrorData) -> TaskErrorResult:
        if self._capability is not None:
            return self._solve_paper(self._capability, data)
        prog = self.program
        p, system, tasks = prog.program, data.system, data.tasks
        n, K = self.n, self.K
        if prog.scatter is not None:  # the ellipsoid sets: every block in one scatter
            p.A.set_many(prog.scatter.a_positions, prog.scatter.a_values(system, K))
            p.b[prog.scatter.b_positions] = tasks.wrenches.ravel()
            sol = p.solve(self.options)
            return self._solved(data, sol)
        for k in range(K):
            p.set_a(prog.s_blocks[k], [[-1.0]])
            for i in range(n):
                p.set_a(prog.g_blocks[k][i], system.G[i])
            r = prog.rows[k]
            p.b[r] = 0.0
            p.b[r + 1 : r + 7] = tasks.wrenches[k]
            prog.force_sets[k].set(system)
        return self._solved(data, p.solve(self.options))

    def _solved(self, data: TaskErrorData, sol: ConicSolution) -> TaskErrorResult:
        prog, n, K = self.program, self.n, self.K
        forces = sol.x[: K * 3 * n].reshape(K, n, 3)
        duals = np.array([sol.z[r + 1 : r + 7] for r in prog.rows])
        res = self._result(data, forces, duals, sol.info.objective, sol.info)
        if not sol.info.status.usable:
            return res
        cap = tuple(fs.capability_duals(sol.z) for fs in prog.force_sets)
        return replace(res, capability_duals=cap)

    # --- cvxpy path ---------------------------------------------------------------------
    def formulate(self) -> TaskErrorForm:
        fs = CvxpyForceSet(self.shape_key)
        T = cp.Parameter((self.K, 6), name="T")
        f = [[cp.Variable(3, name=f"f{k}_{i}") for i in range(self.n)] for k in range(self.K)]
        cons, terms = [], []
        for k in range(self.K):
            cons += fs.constraints(f[k])
            terms.append(cp.norm(T[k] - fs.wrench(f[k]), 2))
            terms += [self.reg * fk[0] for fk in f[k]]
        problem = cp.Problem(cp.Minimize(cp.sum(cp.hstack(terms))), cons)
        return TaskErrorForm(problem, fs, T, f, cons)

    def build_cvxpy(self) -> cp.Problem:
        return self.cvxpy_form.problem

    def assign(self, form: TaskErrorForm, data: TaskErrorData) -> cp.Problem:
        form.forces.assign(data.system)
        form.T.value = data.tasks.wrenches
        return form.problem

    def solve_cvxpy(self, data: TaskErrorData) -> TaskErrorResult:
        if self._capability is not None:
            return self._solve_paper(self._capability, data)
        form = self.cvxpy_form
        info = solve_cvxpy(self.assign(form, data), self.options)
        f = form.f
        if not info.status.usable or f[0][0].value is None:
            nan = np.full((self.K, self.n, 3), np.nan)
            return self._result(data, nan, np.full((self.K, 6), np.nan), np.nan, info)
        forces = np.array([[fi.value for fi in fk] for fk in f])
        return self._result(data, forces, np.full((self.K, 6), np.nan), info.objective, info)

    # --- the paper's model --------------------------------------------------------------
    def _solve_paper(self, capability: WrenchCapability, data: TaskErrorData) -> TaskErrorResult:
        bc = capability.along_basis(data.system)
        tasks = data.tasks
        status = worst_status(bc.infos)
        proj = tasks.wrenches @ bc.basis  # (K, r)
        cap = np.where(proj >= 0, bc.plus, bc.minus)
        mag = np.sign(proj) * np.minimum(cap, np.abs(proj))
        residuals = tasks.wrenches - mag @ bc.basis.T
        # Forces producing sum_j mag_kj b_j: each basis direction's capability forces scaled
        # by mag / capability (in the projection's sense). They give the migration its
        # linearization d e_k / ds = -dG f^k, as the SOCP model's forces do.
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(cap > 0, np.abs(mag) / cap, 0.0)  # (K, r)
        per_dir = np.where((proj >= 0)[:, :, None, None], bc.plus_forces, bc.minus_forces)
        forces = np.einsum("kr,krnc->knc", scale, per_dir)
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
            forces,
            np.full((K, 6), np.nan),
            err,
            info,
            "paper",
            data,
        )

    def _result(
        self,
        data: TaskErrorData,
        forces: Array,
        duals: Array,
        objective: float,
        info: SolveInfo,
    ) -> TaskErrorResult:
        if info.status.usable:
            residuals = data.tasks.wrenches - np.einsum("nij,knj->ki", data.system.G, forces)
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
            data,
        )

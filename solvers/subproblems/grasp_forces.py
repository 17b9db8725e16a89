"""Grasp force optimization for the anticipated load (subproblem 6, SOCP).

Contact forces whose net wrench is the load the fingers must exert on the object,
sum_i G_i f_i = w (e.g. w = [0, 0, m g, 0, 0, 0] holds an object of mass m against gravity),
inside the friction cones and the fingers' capability sets, with one of two objectives:

* ``min_internal``: minimize sum_i ||f_i||^2, the least-squeezing balancing forces;
* ``max_margin``: maximize the friction margin m >= 0, every cone shrunk to
  ||f_t|| <= mu f_n - m (and f_n >= m), the forces farthest from slipping;
* ``grip``: the least-squeezing forces that hold: minimize sum_i ||f_i||^2 with every
  normal force f_n,i >= ``min_normal`` [N] and every force inside the safety cone
  ||f_t,i|| <= (mu_i / ``safety``) f_n,i (``safety`` >= 1), within the capability sets.
  With min_normal = 0 and safety = 1 it is ``min_internal``. With load ``cases`` J > 0 the
  forces must also hold through J disturbances: given per case j and contact i the force
  increment dF_ij the disturbance adds (``grasp_stiffness.stiffness_response``), every
  f_i + dF_ij must meet the same conditions (normal force, safety cone, capability). The
  program carries one copy f^j = f + dF_j of the forces per case (an equality each).

``force_closure`` uses the same machinery without a load or capability: the contacts
close on the object iff the wrench space has rank 6 and some internal force lies strictly
inside every cone (the SOCP's margin, under sum f_n <= 1, is positive).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.conic import ConicProgram
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.contact_system import ContactSystem, as_shape_key
from solvers.subproblems.force_set import CvxpyForceSet, DirectForceSet
from solvers.subproblems.subproblem import Subproblem

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp

OBJECTIVES = ("min_internal", "max_margin", "closure", "grip")


@dataclass(frozen=True)
class GraspForceData:
    """The checked inputs of one grasp-force solve."""

    system: ContactSystem
    load: Array  # (6,) w, the net wrench the fingers exert on the object
    min_normal: float = 0.0  # [N] least normal force per contact (``grip``)
    safety: float = 1.0  # friction safety factor: cones of mu / safety (``grip``)
    increments: Array = field(default_factory=lambda: np.zeros((0, 0, 3)))  # (J, n, 3) [N]

    @property
    def cone_system(self) -> ContactSystem:
        """The system whose friction cones the forces must lie in (mu / safety)."""
        if self.safety == 1.0:
            return self.system
        return replace(self.system, friction=self.system.friction / self.safety)


@dataclass(frozen=True)
class GraspForces:
    forces: Array  # (n, 3) contact coordinates (f_n, f_1, f_2) [N]
    margin: float  # min_i (mu_i f_n,i - ||f_t,i||) at the solution [N]
    info: SolveInfo
    objective: str
    data: GraspForceData
    case_margin: float = float("nan")  # [N] the least margin of f and every f + dF_j


@dataclass(frozen=True)
class GraspForceProgram:
    """The direct SOCP over x = ([m,] f_1, ..., f_n): the balance rows, the blocks of G_i,
    the force set, and the column of f_1 (1 with a margin variable, else 0)."""

    program: ConicProgram
    balance_row: int
    g_blocks: tuple[int, ...]
    forces: DirectForceSet
    offset: int
    normal_rows: tuple[int, ...] = ()  # grip: per copy the first row of f_n,i - min_normal >= 0
    case_rows: tuple[int, ...] = ()  # grip: per case the first row of f^j - f = dF_j
    cases: tuple[DirectForceSet, ...] = ()  # grip: the force sets of the case copies


@dataclass(frozen=True)
class GraspForceForm:
    """The cvxpy form: sum_i G_i f_i = w, f in the force set, the objective's terms."""

    problem: cp.Problem
    forces: CvxpyForceSet
    w: cp.Parameter
    f: list[cp.Variable]
    margin: cp.Variable
    min_normal: cp.Parameter
    increments: list[cp.Parameter]  # per case (3 n,): dF_j flattened


class GraspForceOptimization(
    Subproblem[GraspForceData, GraspForces, GraspForceProgram, GraspForceForm]
):
    """Built once per (shape, objective, cases); ``solve(system, load)`` re-solves."""

    conic = True

    def __init__(
        self,
        shape_key: tuple[object, ...],
        objective: str = "min_internal",
        options: SolverOptions | None = None,
        cases: int = 0,
    ) -> None:
        if objective not in OBJECTIVES:
            raise SubproblemError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        if cases and objective != "grip":
            raise SubproblemError("load cases belong to the 'grip' objective")
        if not (isinstance(cases, int) and cases >= 0):
            raise SubproblemError(f"cases must be an int >= 0, got {cases!r}")
        self.shape_key, self.objective = as_shape_key(shape_key), objective
        self.n, self.cases = self.shape_key.n, cases
        super().__init__(options or SolverOptions())

    @property
    def _uses_margin(self) -> bool:
        return self.objective in ("max_margin", "closure")

    def validate(
        self,
        system: ContactSystem,
        load: ArrayLike = (0, 0, 0, 0, 0, 0),
        min_normal: float = 0.0,
        safety: float = 1.0,
        increments: ArrayLike | None = None,
    ) -> GraspForceData:
        """``min_normal`` [N], ``safety`` and the cases' ``increments`` (J, n, 3) [N] apply to
        the ``grip`` objective only."""
        if system.shape_key != self.shape_key:
            raise SubproblemError(f"system shape {system.shape_key} != {self.shape_key}")
        w = np.asarray(load, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise SubproblemError("a load must be 6 finite numbers")
        if not (np.isfinite(min_normal) and min_normal >= 0):
            raise SubproblemError(f"min_normal must be finite and >= 0, got {min_normal!r}")
        if not (np.isfinite(safety) and safety >= 1):
            raise SubproblemError(f"the friction safety factor must be >= 1, got {safety!r}")
        if self.objective != "grip" and (min_normal != 0.0 or safety != 1.0):
            raise SubproblemError("min_normal and safety belong to the 'grip' objective")
        D = np.zeros((0, self.n, 3)) if increments is None else np.asarray(increments, float)
        if D.shape != (self.cases, self.n, 3) or not np.all(np.isfinite(D)):
            raise SubproblemError(
                f"increments must be ({self.cases}, {self.n}, 3) finite forces, got {D.shape}"
            )
        return GraspForceData(system, w, float(min_normal), float(safety), D)

    # --- direct path --------------------------------------------------------------------
    def build_direct(self) -> GraspForceProgram:
        n, J = self.n, self.cases
        m = 1 if self._uses_margin else 0
        p = ConicProgram(m + 3 * n * (J + 1))
        r = p.rows("zero", 6)
        balance_row = r
        g_blocks = tuple(p.a_block(r, m + 3 * i, (6, 3)) for i in range(n))
        constants: list[tuple[int, ArrayLike]] = []  # A blocks written once
        if self._uses_margin:  # m >= 0: forces stay inside the true cones
            m_row = p.rows("nonneg", 1)
            constants.append((p.a_block(m_row, 0, (1, 1)), [[-1.0]]))
        if self.objective == "closure":
            norm_row = p.rows("nonneg", 1)  # 1 - sum f_n >= 0
            norm_block = p.a_block(norm_row, m, (1, 3 * n))
            constants.append((norm_block, np.tile([1.0, 0.0, 0.0], n)[None, :]))
        fs = DirectForceSet(
            p,
            m,
            self.shape_key,
            margin_col=0 if m else None,
            capability=self.objective != "closure",
        )
        normal_rows: list[int] = []
        case_rows: list[int] = []
        cases: list[DirectForceSet] = []
        if self.objective == "grip":  # min_normal - f_n,i <= 0, i.e. b - A x >= 0
            for j in range(J + 1):
                col = 3 * n * j
                if j:  # f^j - f = dF_j
                    r = p.rows("zero", 3 * n)
                    case_rows.append(r)
                    constants.append((p.a_block(r, col, (3 * n, 3 * n)), np.eye(3 * n)))
                    constants.append((p.a_block(r, 0, (3 * n, 3 * n)), -np.eye(3 * n)))
                    cases.append(DirectForceSet(p, col, self.shape_key))
                r = p.rows("nonneg", n)
                normal_rows.append(r)
                for i in range(n):
                    constants.append((p.a_block(r + i, col + 3 * i, (1, 1)), [[-1.0]]))
        if self.objective in ("min_internal", "grip"):
            squares = p.p_block(0, 0, (3 * n, 3 * n))
        p.finalize()
        for block, value in constants:
            p.set_a(block, value)
        if self.objective in ("min_internal", "grip"):
            p.set_p(squares, 2.0 * np.eye(3 * n))
        else:
            p.q[0] = -1.0
        if self.objective == "closure":
            p.b[norm_row] = 1.0
        return GraspForceProgram(
            p, balance_row, g_blocks, fs, m, tuple(normal_rows), tuple(case_rows), tuple(cases)
        )

    def solve_direct(self, data: GraspForceData) -> GraspForces:
        prog = self.program
        p, system = prog.program, data.system
        for i in range(self.n):
            p.set_a(prog.g_blocks[i], system.G[i])
        p.b[prog.balance_row : prog.balance_row + 6] = data.load
        for r in prog.normal_rows:
            p.b[r : r + self.n] = -data.min_normal
        for r, D in zip(prog.case_rows, data.increments, strict=True):
            p.b[r : r + 3 * self.n] = D.ravel()
        prog.forces.set(data.cone_system)
        for fs in prog.cases:
            fs.set(data.cone_system)
        sol = p.solve(self.options)
        forces = sol.x[prog.offset : prog.offset + 3 * self.n].reshape(self.n, 3)
        return self._result(data, forces, sol.info)

    # --- cvxpy path ---------------------------------------------------------------------
    def formulate(self) -> GraspForceForm:
        fs = CvxpyForceSet(self.shape_key)
        w = cp.Parameter(6, name="w")
        f = [cp.Variable(3, name=f"f{i}") for i in range(self.n)]
        m = cp.Variable(name="margin")
        fmin = cp.Parameter(nonneg=True, name="min_normal")
        D = [cp.Parameter(3 * self.n, name=f"dF{j}") for j in range(self.cases)]
        cons = [fs.wrench(f) == w]
        if self.objective in ("min_internal", "grip"):
            cons += fs.constraints(f)
            if self.objective == "grip":
                cons += [fi[0] >= fmin for fi in f]
            for j, Dj in enumerate(D):  # the case copies f^j = f + dF_j
                fj = [cp.Variable(3, name=f"f{i}_case{j}") for i in range(self.n)]
                cons += [fj[i] == f[i] + Dj[3 * i : 3 * i + 3] for i in range(self.n)]
                cons += fs.constraints(fj) + [fji[0] >= fmin for fji in fj]
            obj: cp.Minimize | cp.Maximize = cp.Minimize(cp.sum([cp.sum_squares(fi) for fi in f]))
        else:
            cons += fs.constraints(f, margin=m, capability=self.objective != "closure")
            cons.append(m >= 0)
            if self.objective == "closure":
                cons.append(cp.sum([fi[0] for fi in f]) <= 1)
            obj = cp.Maximize(m)
        return GraspForceForm(cp.Problem(obj, cons), fs, w, f, m, fmin, D)

    def build_cvxpy(self) -> cp.Problem:
        return self.cvxpy_form.problem

    def assign(self, form: GraspForceForm, data: GraspForceData) -> cp.Problem:
        form.forces.assign(data.cone_system)
        form.w.value = data.load
        form.min_normal.value = data.min_normal
        for Dj, value in zip(form.increments, data.increments, strict=True):
            Dj.value = value.ravel()
        return form.problem

    def solve_cvxpy(self, data: GraspForceData) -> GraspForces:
        form = self.cvxpy_form
        info = solve_cvxpy(self.assign(form, data), self.options)
        if not info.status.usable or form.f[0].value is None:
            return self._result(data, np.full((self.n, 3), np.nan), info)
        return self._result(data, np.array([fi.value for fi in form.f]), info)

    def _result(self, data: GraspForceData, forces: Array, info: SolveInfo) -> GraspForces:
        mu = data.system.friction
        margin = float(np.min(mu * forces[:, 0] - np.linalg.norm(forces[:, 1:], axis=1)))
        worst = margin
        if len(data.increments):  # the cases' forces f + dF_j against the true cones
            F = forces[None] + data.increments
            worst = min(worst, float(np.min(mu * F[..., 0] - np.linalg.norm(F[..., 1:], axis=2))))
        return GraspForces(forces, margin, info, self.objective, data, worst)


CLOSURE_TOLERANCE = 1e-7  # [N]: margin above which an internal force is strictly interior


def force_closure_margin(system: ContactSystem, options: SolverOptions | None = None) -> float:
    """The largest cone margin of an internal force with sum f_n <= 1 (0 when none is
    strictly interior); with rank 6 a positive margin means force closure."""
    res = GraspForceOptimization(system.shape_key, "closure", options).solve(system)
    return max(res.margin, 0.0) if res.info.status.usable else 0.0

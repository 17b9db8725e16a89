"""Grasp force optimization for the anticipated load (subproblem 7, SOCP).

Contact forces whose net wrench is the load the fingers must exert on the object,
sum_i G_i f_i = w (e.g. w = [0, 0, m g, 0, 0, 0] holds an object of mass m against gravity),
inside the friction cones and the fingers' capability sets, with one of two objectives:

* ``min_internal``: minimize sum_i ||f_i||^2, the least-squeezing balancing forces;
* ``max_margin``: maximize the friction margin m >= 0, every cone shrunk to
  ||f_t|| <= mu f_n - m (and f_n >= m), the forces farthest from slipping.

``force_closure`` uses the same machinery without a load or capability: the contacts
close on the object iff the wrench space has rank 6 and some internal force lies strictly
inside every cone (the SOCP's margin, under sum f_n <= 1, is positive).
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.conic import ConicProgram
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.force_set import CvxpyForceSet, DirectForceSet

OBJECTIVES = ("min_internal", "max_margin", "closure")


@dataclass(frozen=True)
class GraspForces:
    forces: Array  # (n, 3) contact coordinates (f_n, f_1, f_2) [N]
    margin: float  # min_i (mu_i f_n,i - ||f_t,i||) at the solution [N]
    info: SolveInfo
    objective: str


class GraspForceOptimization:
    """Built once per (shape, objective); ``solve`` re-solves for a new system and load."""

    def __init__(
        self,
        shape_key: tuple[object, ...],
        objective: str = "min_internal",
        options: SolverOptions | None = None,
    ) -> None:
        if objective not in OBJECTIVES:
            raise SubproblemError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        self.shape_key, self.objective = shape_key, objective
        self.options = options or SolverOptions()
        self.n = int(shape_key[0])  # type: ignore[call-overload]
        self._direct: ConicProgram | None = None
        self._cvx: tuple[cp.Problem, CvxpyForceSet, cp.Parameter, list, cp.Variable] | None = None

    @property
    def _uses_margin(self) -> bool:
        return self.objective != "min_internal"

    def _build_direct(self) -> None:
        n = self.n
        m = 1 if self._uses_margin else 0
        p = ConicProgram(m + 3 * n)
        r = p.rows("zero", 6)
        self._balance_row = r
        self._g = [p.a_block(r, m + 3 * i, (6, 3)) for i in range(n)]
        if self._uses_margin:  # m >= 0: forces stay inside the true cones
            self._m_row = p.rows("nonneg", 1)
            self._m_block = p.a_block(self._m_row, 0, (1, 1))
        if self.objective == "closure":
            rn = p.rows("nonneg", 1)  # 1 - sum f_n >= 0
            self._norm = (p.a_block(rn, m, (1, 3 * n)), rn)
        self._fs = DirectForceSet(
            p,
            m,
            self.shape_key,
            margin_col=0 if m else None,
            capability=self.objective != "closure",
        )
        if self.objective == "min_internal":
            self._P = p.p_block(0, 0, (3 * n, 3 * n))
        p.finalize()
        if self.objective == "min_internal":
            p.set_p(self._P, 2.0 * np.eye(3 * n))
        else:
            p.q[0] = -1.0
            p.set_a(self._m_block, [[-1.0]])
        if self.objective == "closure":
            blk, rn = self._norm
            p.set_a(blk, np.tile([1.0, 0.0, 0.0], n)[None, :])
            p.b[rn] = 1.0
        self._direct = p

    def _solve_direct(self, system: ContactSystem, w: Array) -> GraspForces:
        if self._direct is None:
            self._build_direct()
        p = self._direct
        assert p is not None
        for i in range(self.n):
            p.set_a(self._g[i], system.G[i])
        p.b[self._balance_row : self._balance_row + 6] = w
        self._fs.set(system)
        sol = p.solve(self.options)
        off = 1 if self._uses_margin else 0
        return self._result(system, sol.x[off:].reshape(self.n, 3), sol.info)

    def build_cvxpy(self) -> cp.Problem:
        if self._cvx is None:
            fs = CvxpyForceSet(self.shape_key)
            w = cp.Parameter(6, name="w")
            f = [cp.Variable(3, name=f"f{i}") for i in range(self.n)]
            m = cp.Variable(name="margin")
            cons = [fs.wrench(f) == w]
            if self.objective == "min_internal":
                cons += fs.constraints(f)
                obj: cp.Minimize | cp.Maximize = cp.Minimize(
                    cp.sum([cp.sum_squares(fi) for fi in f])
                )
            else:
                cons += fs.constraints(f, margin=m, capability=self.objective != "closure")
                cons.append(m >= 0)
                if self.objective == "closure":
                    cons.append(cp.sum([fi[0] for fi in f]) <= 1)
                obj = cp.Maximize(m)
            self._cvx = (cp.Problem(obj, cons), fs, w, f, m)
        return self._cvx[0]

    def _solve_cvxpy(self, system: ContactSystem, w: Array) -> GraspForces:
        prob = self.build_cvxpy()
        assert self._cvx is not None
        _, fs, wp, f, _ = self._cvx
        fs.assign(system)
        wp.value = w
        info = solve_cvxpy(prob, self.options)
        if not info.status.usable or f[0].value is None:
            return self._result(system, np.full((self.n, 3), np.nan), info)
        return self._result(system, np.array([fi.value for fi in f]), info)

    def _result(self, system: ContactSystem, forces: Array, info: SolveInfo) -> GraspForces:
        margin = float(
            np.min(system.friction * forces[:, 0] - np.linalg.norm(forces[:, 1:], axis=1))
        )
        return GraspForces(forces, margin, info, self.objective)

    def solve(self, system: ContactSystem, load: ArrayLike = (0, 0, 0, 0, 0, 0)) -> GraspForces:
        if system.shape_key != self.shape_key:
            raise SubproblemError(f"system shape {system.shape_key} != {self.shape_key}")
        w = np.asarray(load, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise SubproblemError("a load must be 6 finite numbers")
        if self.options.direct:
            return self._solve_direct(system, w)
        return self._solve_cvxpy(system, w)


CLOSURE_TOLERANCE = 1e-7  # [N]: margin above which an internal force is strictly interior


def force_closure_margin(system: ContactSystem, options: SolverOptions | None = None) -> float:
    """The largest cone margin of an internal force with sum f_n <= 1 (0 when none is
    strictly interior); with rank 6 a positive margin means force closure."""
    res = GraspForceOptimization(system.shape_key, "closure", options).solve(system)
    return max(res.margin, 0.0) if res.info.status.usable else 0.0

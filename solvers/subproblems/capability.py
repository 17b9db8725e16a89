"""Contact-system capability along a wrench direction (subproblem 1, SOCP).

    maximize t  s.t.  sum_i G_i f_i = t d,  f_i in its friction cone and capability set,

with d a unit wrench. Along the orthonormal basis b_j of the contacts' wrench space (both
senses) this is the paper's "contact system capability along b_i".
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
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.force_set import CvxpyForceSet, DirectForceSet
from solvers.subproblems.rank import wrench_space_basis


@dataclass(frozen=True)
class CapabilityResult:
    value: float  # t*: the largest multiple of the unit direction the contacts can produce
    forces: Array  # (n, 3) contact-coordinate forces achieving it
    info: SolveInfo


@dataclass(frozen=True)
class BasisCapability:
    """Capability along +b_j and -b_j of the wrench space's orthonormal basis (6, r)."""

    basis: Array
    plus: Array  # (r,)
    minus: Array  # (r,)
    infos: tuple[SolveInfo, ...]


class WrenchCapability:
    """Built once per contact-system shape; ``solve`` re-solves with new data."""

    def __init__(self, shape_key: tuple[object, ...], options: SolverOptions | None = None):
        self.shape_key = shape_key
        self.options = options or SolverOptions()
        self.n = int(shape_key[0])  # type: ignore[call-overload]
        self._direct: ConicProgram | None = None
        self._cvx: tuple[cp.Problem, CvxpyForceSet, cp.Parameter, list, cp.Variable] | None = None

    # --- fast path ----------------------------------------------------------------------
    def _build_direct(self) -> None:
        n = self.n
        p = ConicProgram(1 + 3 * n)
        r = p.rows("zero", 6)
        self._t_block = p.a_block(r, 0, (6, 1))
        self._g_blocks = [p.a_block(r, 1 + 3 * i, (6, 3)) for i in range(n)]
        self._forces = DirectForceSet(p, 1, self.shape_key)
        p.finalize()
        p.q[0] = -1.0
        self._direct = p

    def _solve_direct(self, system: ContactSystem, d: Array) -> CapabilityResult:
        if self._direct is None:
            self._build_direct()
        p = self._direct
        assert p is not None
        p.set_a(self._t_block, -d[:, None])
        for i in range(self.n):
            p.set_a(self._g_blocks[i], system.G[i])
        self._forces.set(system)
        sol = p.solve(self.options)
        return CapabilityResult(float(sol.x[0]), sol.x[1:].reshape(self.n, 3), sol.info)

    # --- cvxpy path ---------------------------------------------------------------------
    def build_cvxpy(self) -> cp.Problem:
        if self._cvx is None:
            fs = CvxpyForceSet(self.shape_key)
            d = cp.Parameter(6, name="d")
            f = [cp.Variable(3, name=f"f{i}") for i in range(self.n)]
            t = cp.Variable(name="t")
            cons = [fs.wrench(f) == t * d, *fs.constraints(f)]
            self._cvx = (cp.Problem(cp.Maximize(t), cons), fs, d, f, t)
        return self._cvx[0]

    def _solve_cvxpy(self, system: ContactSystem, d: Array) -> CapabilityResult:
        prob = self.build_cvxpy()
        assert self._cvx is not None
        _, fs, dp, f, t = self._cvx
        fs.assign(system)
        dp.value = d
        info = solve_cvxpy(prob, self.options)
        if not info.status.usable or t.value is None:
            return CapabilityResult(np.nan, np.full((self.n, 3), np.nan), info)
        return CapabilityResult(float(t.value), np.array([fi.value for fi in f]), info)

    # --- API ----------------------------------------------------------------------------
    def solve(self, system: ContactSystem, direction: ArrayLike) -> CapabilityResult:
        if system.shape_key != self.shape_key:
            raise SubproblemError(f"system shape {system.shape_key} != {self.shape_key}")
        d = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(d))
        if d.shape != (6,) or not np.isfinite(norm) or norm == 0:
            raise SubproblemError("a direction must be a non-zero finite 6-vector")
        d = d / norm
        if self.options.direct:
            return self._solve_direct(system, d)
        return self._solve_cvxpy(system, d)

    def along_basis(self, system: ContactSystem) -> BasisCapability:
        """Capabilities along +-b_j of the wrench space's orthonormal basis."""
        basis = wrench_space_basis(system)
        plus: list[float] = []
        minus: list[float] = []
        infos: list[SolveInfo] = []
        for j in range(basis.shape[1]):
            for sign, out in ((1.0, plus), (-1.0, minus)):
                res = self.solve(system, sign * basis[:, j])
                out.append(max(res.value, 0.0) if res.info.status.usable else 0.0)
                infos.append(res.info)
        return BasisCapability(basis, np.array(plus), np.array(minus), tuple(infos))


def worst_status(infos: tuple[SolveInfo, ...] | list[SolveInfo]) -> SolveStatus:
    """The least favourable status of several solves (optimal only if all are)."""
    order = [
        SolveStatus.OPTIMAL,
        SolveStatus.INACCURATE,
        SolveStatus.TIME_LIMIT,
        SolveStatus.UNBOUNDED,
        SolveStatus.INFEASIBLE,
        SolveStatus.ERROR,
    ]
    return max((i.status for i in infos), key=order.index, default=SolveStatus.OPTIMAL)

"""A quadratic program  min 1/2 x'Px + q'x  s.t.  l <= A x <= u  with a fixed pattern,
solved by OSQP (built once, updated in place) or by Clarabel (as a conic program).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from robot_models.arrays import Array
from solvers.programs.conic import ConicProgram
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.programs.template import BlockProgram

if TYPE_CHECKING:
    import osqp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import osqp

_OSQP_STATUS = {
    1: SolveStatus.OPTIMAL,
    2: SolveStatus.INACCURATE,
    3: SolveStatus.INFEASIBLE,
    4: SolveStatus.INFEASIBLE,
    5: SolveStatus.UNBOUNDED,
    6: SolveStatus.UNBOUNDED,
    7: SolveStatus.INACCURATE,  # max iterations
    8: SolveStatus.TIME_LIMIT,
    9: SolveStatus.ERROR,  # non-convex
    10: SolveStatus.ERROR,
    11: SolveStatus.ERROR,
}


@dataclass(frozen=True)
class QPSolution:
    x: Array
    y: Array  # duals of the rows l <= A x <= u (OSQP's sign convention)
    info: SolveInfo


class QuadraticProgram(BlockProgram):
    """Row groups are equalities (A x = u) or ranges (l <= A x <= u); a block lies in one group.

    Next to the OSQP form it keeps the same problem as a conic program for Clarabel, each
    range group as two orthant blocks (u - A x >= 0, A x - l >= 0), filled in place too.
    """

    def __init__(self, n_vars: int) -> None:
        super().__init__(n_vars)
        self._groups: list[tuple[int, int, bool, int]] = []  # (first row, size, eq, conic row)
        self.q = np.zeros(n_vars)
        self.l = np.zeros(0)
        self.u = np.zeros(0)
        self._osqp: osqp.OSQP | None = None
        self._osqp_options: SolverOptions | None = None
        self.conic = ConicProgram(n_vars)
        self._conic_blocks: list[tuple[int, int | None]] = []
        self._eq_mask: NDArray[np.bool_] | None = None

    def rows(self, size: int, equality: bool = False) -> int:
        first = self.m
        conic_row = self.conic.rows(
            "zero" if equality else "nonneg", size if equality else 2 * size
        )
        self._groups.append((first, size, equality, conic_row))
        self.m += size
        return first

    def _group(self, row: int, height: int) -> tuple[int, int, bool, int]:
        for g in self._groups:
            if g[0] <= row and row + height <= g[0] + g[1]:
                return g
        raise ValueError("a block must lie inside one row group")

    def a_block(self, row: int, col: int, shape: tuple[int, int]) -> int:
        first, size, eq, crow = self._group(row, shape[0])
        r = crow + row - first
        upper = self.conic.a_block(r, col, shape)
        lower = None if eq else self.conic.a_block(r + size, col, shape)
        self._conic_blocks.append((upper, lower))
        return super().a_block(row, col, shape)

    def p_block(self, row: int, col: int, shape: tuple[int, int]) -> int:
        self.conic.p_block(row, col, shape)
        return super().p_block(row, col, shape)

    def finalize(self) -> None:
        self._build_templates()
        self.conic.finalize()
        self.l = np.zeros(self.m)
        self.u = np.zeros(self.m)

    def solve(self, options: SolverOptions) -> QPSolution:
        if options.solver.lower() == "osqp":
            return self._solve_osqp(options)
        return self._solve_clarabel(options)

    def _bounds(self) -> tuple[Array, Array]:
        """(l, u) with l = u on the equality rows."""
        if self._eq_mask is None:
            mask = np.zeros(self.m, dtype=bool)
            for first, size, eq, _ in self._groups:
                mask[first : first + size] = eq
            self._eq_mask = mask
        return np.where(self._eq_mask, self.u, self.l), self.u.copy()

    def _solve_osqp(self, options: SolverOptions) -> QPSolution:
        t0 = time.perf_counter()
        lo, hi = self._bounds()
        try:
            if self._osqp is None or options != self._osqp_options:
                self._osqp = osqp.OSQP()
                kw: dict[str, object] = dict(
                    verbose=False,
                    eps_abs=max(options.tolerance, 1e-10),
                    eps_rel=max(options.tolerance, 1e-10),
                    max_iter=50 * options.max_iterations,
                    polishing=False,
                )
                if options.time_limit_s is not None:
                    kw["time_limit"] = options.time_limit_s
                # OSQP writes updates into the arrays given to setup: hand it copies.
                self._osqp.setup(self.P.matrix(), self.q.copy(), self.A.matrix(), lo, hi, **kw)
                self._osqp_options = options
                bare = 0.0
            else:
                q, Px, Ax = self.q.copy(), self.P.data(), self.A.data()
                t1 = time.perf_counter()
                self._osqp.update(q=q, l=lo, u=hi, Px=Px, Ax=Ax)  # refactors the KKT matrix
                bare = time.perf_counter() - t1
            t1 = time.perf_counter()
            res = self._osqp.solve(raise_error=False)
            bare += time.perf_counter() - t1
        except Exception as exc:  # OSQPException, ValueError from bad data
            self._osqp = None
            info = SolveInfo(
                SolveStatus.ERROR,
                "osqp",
                0,
                time.perf_counter() - t0,
                message=f"{type(exc).__name__}: {exc}",
            )
            return QPSolution(np.full(self.n, np.nan), np.full(self.m, np.nan), info)
        status = _OSQP_STATUS.get(int(res.info.status_val), SolveStatus.ERROR)
        x = np.asarray(res.x, dtype=float)
        if status.usable and not np.all(np.isfinite(x)):
            status = SolveStatus.ERROR
        info = SolveInfo(
            status,
            "osqp",
            int(res.info.iter),
            bare,
            float(res.info.obj_val),
            message=str(res.info.status),
        )
        return QPSolution(x, np.asarray(res.y, dtype=float), info)

    def _solve_clarabel(self, options: SolverOptions) -> QPSolution:
        """The conic mirror is filled only here, so the OSQP path pays nothing for it."""
        c = self.conic
        for i, (upper, lower) in enumerate(self._conic_blocks):
            v = self.A.get(i)
            c.set_a(upper, v)
            if lower is not None:
                c.set_a(lower, -v)
        for i in range(len(self._P_blocks)):
            full = self.P.get(i)
            c.set_p(i, full)
        c.q[:] = self.q
        y = np.zeros(self.m)
        for first, size, eq, crow in self._groups:
            if eq:
                c.b[crow : crow + size] = self.u[first : first + size]
            else:
                c.b[crow : crow + size] = self.u[first : first + size]
                c.b[crow + size : crow + 2 * size] = -self.l[first : first + size]
        sol = c.solve(options)
        for first, size, eq, crow in self._groups:
            z = sol.z[crow : crow + size]
            y[first : first + size] = z if eq else z - sol.z[crow + size : crow + 2 * size]
        return QPSolution(sol.x, y, sol.info)

"""A conic program  min 1/2 x'Px + q'x  s.t.  A x + s = b,  s in K  with a fixed pattern,
solved by Clarabel directly, its solver built once and updated in place on every re-solve.

K is a product of zero cones (equalities), nonnegative orthants and second-order cones,
in the order the rows were added.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np

from robot_models.arrays import Array
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus
from solvers.programs.template import BlockProgram

_CLARABEL_STATUS = {
    "Solved": SolveStatus.OPTIMAL,
    "AlmostSolved": SolveStatus.INACCURATE,
    "PrimalInfeasible": SolveStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolveStatus.INFEASIBLE,
    "DualInfeasible": SolveStatus.UNBOUNDED,
    "AlmostDualInfeasible": SolveStatus.UNBOUNDED,
    "MaxTime": SolveStatus.TIME_LIMIT,
    "MaxIterations": SolveStatus.INACCURATE,
    "InsufficientProgress": SolveStatus.INACCURATE,
    "NumericalError": SolveStatus.ERROR,
    "Unsolved": SolveStatus.ERROR,
    "CallbackTerminated": SolveStatus.ERROR,
}


@dataclass(frozen=True)
class ConicSolution:
    x: Array
    z: Array  # duals of the rows (A x + s = b)
    s: Array
    info: SolveInfo


class ConicProgram(BlockProgram):
    """Rows are added as cones; blocks of A and P are declared; data is set, then solved."""

    def __init__(self, n_vars: int) -> None:
        super().__init__(n_vars)
        self._cones: list[tuple[str, int]] = []
        self.b = np.zeros(0)
        self.q = np.zeros(n_vars)
        self._solver: clarabel.DefaultSolver | None = None
        self._options: SolverOptions | None = None

    # --- structure ----------------------------------------------------------------------
    def rows(self, cone: str, size: int) -> int:
        """Append ``size`` rows of cone ``zero``, ``nonneg`` or ``soc``; returns the first row."""
        if cone not in ("zero", "nonneg", "soc"):
            raise ValueError(f"unknown cone {cone!r}")
        first = self.m
        if cone != "soc" and self._cones and self._cones[-1][0] == cone:
            self._cones[-1] = (cone, self._cones[-1][1] + size)
        else:
            self._cones.append((cone, size))
        self.m += size
        return first

    def finalize(self) -> None:
        self._build_templates()
        self.b = np.zeros(self.m)

    @property
    def cones(self) -> list[object]:
        make = {
            "zero": clarabel.ZeroConeT,
            "nonneg": clarabel.NonnegativeConeT,
            "soc": clarabel.SecondOrderConeT,
        }
        return [make[k](n) for k, n in self._cones]

    # --- solve --------------------------------------------------------------------------
    def solve(self, options: SolverOptions) -> ConicSolution:
        """Solve with the current data; the Clarabel solver is built on the first call only."""
        t0 = time.perf_counter()
        try:
            if self._solver is None or options != self._options:
                self._solver = clarabel.DefaultSolver(
                    self.P.matrix(),
                    self.q.copy(),
                    self.A.matrix(),
                    self.b.copy(),
                    self.cones,
                    clarabel_settings(options),
                )
                self._options = options
                bare = 0.0
            else:
                P, q, A, b = self.P.data(), self.q.copy(), self.A.data(), self.b.copy()
                t1 = time.perf_counter()
                self._solver.update(P=P, q=q, A=A, b=b)
                bare = time.perf_counter() - t1
            t1 = time.perf_counter()
            sol = self._solver.solve()
            bare += time.perf_counter() - t1
        except BaseException as exc:  # a Rust panic surfaces as a BaseException
            if isinstance(exc, KeyboardInterrupt | SystemExit):
                raise
            self._solver = None
            info = SolveInfo(
                SolveStatus.ERROR,
                "clarabel",
                0,
                time.perf_counter() - t0,
                message=f"{type(exc).__name__}: {exc}",
            )
            return ConicSolution(
                np.full(self.n, np.nan), np.full(self.m, np.nan), np.full(self.m, np.nan), info
            )
        status = _CLARABEL_STATUS.get(str(sol.status), SolveStatus.ERROR)
        x = np.asarray(sol.x, dtype=float)
        if not np.all(np.isfinite(x)) and status.usable:
            status = SolveStatus.ERROR
        info = SolveInfo(
            status,
            "clarabel",
            int(sol.iterations),
            bare,
            float(sol.obj_val),
            message=str(sol.status),
        )
        return ConicSolution(
            x, np.asarray(sol.z, dtype=float), np.asarray(sol.s, dtype=float), info
        )


def clarabel_settings(options: SolverOptions) -> clarabel.DefaultSettings:
    """Clarabel settings for ``options``, with what in-place data updates require."""
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.presolve_enable = False  # in-place updates need the original rows
    st.input_sparse_dropzeros = False
    st.chordal_decomposition_enable = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = options.tolerance
    st.tol_infeas_abs = st.tol_infeas_rel = min(options.tolerance, 1e-8)
    st.max_iter = options.max_iterations
    if options.time_limit_s is not None:
        st.time_limit = options.time_limit_s
    return st

"""Solver outcomes as one domain status, solver options, and the figures of each solve."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from solvers.errors import SubproblemError


class SolveStatus(StrEnum):
    """Every solver outcome maps to exactly one of these."""

    OPTIMAL = "optimal"
    INACCURATE = "inaccurate"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    TIME_LIMIT = "time_limit"
    ERROR = "error"

    @property
    def usable(self) -> bool:
        """Whether the primal solution may be used (optimal or inaccurate)."""
        return self in (SolveStatus.OPTIMAL, SolveStatus.INACCURATE)


_FAVOUR = (
    SolveStatus.OPTIMAL,
    SolveStatus.INACCURATE,
    SolveStatus.TIME_LIMIT,
    SolveStatus.UNBOUNDED,
    SolveStatus.INFEASIBLE,
    SolveStatus.ERROR,
)


DIRECT_SOLVERS = ("clarabel", "osqp")


@dataclass(frozen=True)
class SolverOptions:
    """Which solver, how accurately, how long.

    ``solver``: "clarabel" (default) or "osqp" run directly on prebuilt matrices (the fast
    path; osqp for QPs only); any other name (e.g. "scs", "highs", "ecos") or
    ``backend="cvxpy"`` goes through the cvxpy formulation of the same problem.
    ``tolerance`` is the relative/absolute gap and feasibility tolerance; ``time_limit_s``
    caps one solve [s].
    """

    solver: str = "clarabel"
    backend: str = "direct"  # "direct" or "cvxpy"
    tolerance: float = 1e-8
    time_limit_s: float | None = None
    max_iterations: int = 200

    def __post_init__(self) -> None:
        if self.backend not in ("direct", "cvxpy"):
            raise SubproblemError(f"backend must be 'direct' or 'cvxpy', got {self.backend!r}")
        if not (math.isfinite(self.tolerance) and 0 < self.tolerance < 1):
            raise SubproblemError(f"tolerance must be in (0, 1), got {self.tolerance!r}")
        if self.time_limit_s is not None and not (
            math.isfinite(self.time_limit_s) and self.time_limit_s > 0
        ):
            raise SubproblemError(f"time_limit_s must be > 0, got {self.time_limit_s!r}")
        if self.max_iterations < 1:
            raise SubproblemError("max_iterations must be >= 1")

    @property
    def direct(self) -> bool:
        """Whether a conic program (SOCP) takes the direct path: Clarabel only."""
        return self.backend == "direct" and self.solver.lower() == "clarabel"

    @property
    def direct_qp(self) -> bool:
        """Whether a QP takes the direct path: OSQP or Clarabel."""
        return self.backend == "direct" and self.solver.lower() in DIRECT_SOLVERS


@dataclass(frozen=True)
class SolveInfo:
    """What one solve reports: status, solver, iterations, objective, and ``solve_time_s``,
    the wall-clock time [s] spent inside the solver library on a re-solve: its in-place
    data update (OSQP refactors there) plus its solve call, no data handling of ours."""

    status: SolveStatus
    solver: str
    iterations: int = 0
    solve_time_s: float = 0.0
    objective: float = math.nan
    message: str = ""


def worst_status(infos: tuple[SolveInfo, ...] | list[SolveInfo]) -> SolveStatus:
    """The least favourable status of several solves (optimal only if all are)."""
    return max((i.status for i in infos), key=_FAVOUR.index, default=SolveStatus.OPTIMAL)

"""The convex-program machinery: fixed-pattern sparse templates, conic (Clarabel) and
quadratic (OSQP / Clarabel) programs updated in place, the cvxpy path, and the domain status
every solver outcome maps to."""

from solvers.programs.conic import ConicProgram, ConicSolution, clarabel_settings
from solvers.programs.cvx import installed, solve_cvxpy
from solvers.programs.qp import QPSolution, QuadraticProgram
from solvers.programs.status import (
    DIRECT_SOLVERS,
    SolveInfo,
    SolverOptions,
    SolveStatus,
    worst_status,
)
from solvers.programs.template import BlockProgram, SparseTemplate

__all__ = [
    "DIRECT_SOLVERS",
    "BlockProgram",
    "ConicProgram",
    "ConicSolution",
    "QPSolution",
    "QuadraticProgram",
    "SolveInfo",
    "SolveStatus",
    "SolverOptions",
    "SparseTemplate",
    "clarabel_settings",
    "installed",
    "solve_cvxpy",
    "worst_status",
]

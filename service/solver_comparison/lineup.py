"""The solvers compared: the fast path (Clarabel and OSQP directly) and every installed cvxpy
solver that applies, each against one high-accuracy reference."""

from __future__ import annotations

from solvers.programs.cvx import installed
from solvers.programs.status import SolverOptions

SOCP_CVXPY = ("clarabel", "scs", "ecos")
QP_CVXPY = ("osqp", "clarabel", "scs", "ecos", "piqp", "proxqp", "daqp", "highs")
REF = SolverOptions(tolerance=1e-10, max_iterations=400)  # Clarabel direct, tolerance 1e-10
LIMIT = 2.0  # [s] per solve: a solver that hangs (HiGHS on some tiny QPs) is cut off

Lineup = list[tuple[str, SolverOptions]]  # (label, options) per solver


def socp_lineup() -> Lineup:
    """Clarabel direct, then the installed cvxpy SOCP solvers (tolerance 1e-8)."""
    have = set(installed())
    return [("clarabel (direct)", SolverOptions())] + [
        (
            f"{s} (cvxpy)",
            SolverOptions(solver=s, backend="cvxpy", tolerance=1e-8, time_limit_s=LIMIT),
        )
        for s in SOCP_CVXPY
        if s in have
    ]


def qp_lineup() -> Lineup:
    """OSQP and Clarabel direct, then the installed cvxpy QP solvers (tolerance 1e-6)."""
    have = set(installed())
    return [
        ("osqp (direct)", SolverOptions(solver="osqp", tolerance=1e-6)),
        ("clarabel (direct)", SolverOptions()),
    ] + [
        (
            f"{s} (cvxpy)",
            SolverOptions(solver=s, backend="cvxpy", tolerance=1e-6, time_limit_s=LIMIT),
        )
        for s in QP_CVXPY
        if s in have
    ]


def plan_solvers() -> list[str]:
    """The SOCP solvers whole plans run with: Clarabel, then the installed cvxpy ones."""
    have = set(installed())
    return [s for s in ("clarabel", *SOCP_CVXPY[1:]) if s in have]

"""Running a cvxpy problem under SolverOptions, mapped to the domain status."""

from __future__ import annotations

import functools
import math
import time
import warnings
from typing import TYPE_CHECKING

from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp

_STATUS = {  # cvxpy's status names (cp.OPTIMAL, ...), spelt out: no import to read them
    "optimal": SolveStatus.OPTIMAL,
    "optimal_inaccurate": SolveStatus.INACCURATE,
    "infeasible": SolveStatus.INFEASIBLE,
    "infeasible_inaccurate": SolveStatus.INFEASIBLE,
    "unbounded": SolveStatus.UNBOUNDED,
    "unbounded_inaccurate": SolveStatus.UNBOUNDED,
    "user_limit": SolveStatus.TIME_LIMIT,
    "solver_error": SolveStatus.ERROR,
}


def installed() -> list[str]:
    """cvxpy's installed solvers, lower case (looked up once per process: cvxpy tries to
    import every solver it knows, 2-3 ms, and what is installed does not change under a
    running process)."""
    return list(_installed())


@functools.cache
def _installed() -> tuple[str, ...]:
    return tuple(sorted(s.lower() for s in cp.installed_solvers()))


def _solver_kwargs(name: str, options: SolverOptions) -> dict[str, object]:
    tol, tl = options.tolerance, options.time_limit_s
    kw: dict[str, object] = {}
    if name == "CLARABEL":
        kw = {
            "tol_gap_abs": tol,
            "tol_gap_rel": tol,
            "tol_feas": tol,
            "max_iter": options.max_iterations,
        }
        if tl:
            kw["time_limit"] = tl
    elif name == "OSQP":
        kw = {
            "eps_abs": max(tol, 1e-10),
            "eps_rel": max(tol, 1e-10),
            "max_iter": 50 * options.max_iterations,
            "polish": False,
        }
        if tl:
            kw["time_limit"] = tl
    elif name == "SCS":
        kw = {"eps_abs": max(tol, 1e-9), "eps_rel": max(tol, 1e-9)}
        if tl:
            kw["time_limit_secs"] = tl
    elif name == "ECOS":
        kw = {"abstol": tol, "reltol": tol, "feastol": tol, "max_iters": options.max_iterations}
    elif name == "HIGHS" and tl:
        kw = {"time_limit": tl}
    return kw


def solve_cvxpy(problem: cp.Problem, options: SolverOptions) -> SolveInfo:
    """Solve; every outcome (including a raised solver error) becomes a SolveInfo."""
    name = options.solver.upper()
    t0 = time.perf_counter()
    if name not in cp.installed_solvers():
        return SolveInfo(
            SolveStatus.ERROR,
            options.solver,
            message=(
                f"solver {options.solver!r} is not installed; installed: {', '.join(installed())}"
            ),
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            problem.solve(solver=name, verbose=False, **_solver_kwargs(name, options))
    except (cp.error.SolverError, cp.error.DCPError, ValueError, ArithmeticError) as exc:
        return SolveInfo(
            SolveStatus.ERROR,
            options.solver,
            0,
            time.perf_counter() - t0,
            message=f"{type(exc).__name__}: {exc}",
        )
    status = _STATUS.get(problem.status, SolveStatus.ERROR)
    stats = problem.solver_stats
    value = problem.value
    objective = float(value) if value is not None and math.isfinite(float(value)) else math.nan
    return SolveInfo(
        status,
        options.solver,
        int(getattr(stats, "num_iters", 0) or 0),
        float(getattr(stats, "solve_time", 0.0) or 0.0),
        objective,
        message=str(problem.status),
    )

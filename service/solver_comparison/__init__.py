"""Compare solvers on the planner's real subproblems.

Instances: the final contact systems of real plans (the paper's experiments and the
Allegro grasps, from the examples) and random valid grasps with 1 to 16 contacts. Every
subproblem runs through every installed solver that applies: Clarabel and OSQP directly
(the fast path), and through cvxpy Clarabel, SCS, ECOS (SOCPs and QPs), OSQP, PIQP,
ProxQP, DAQP, HiGHS (QPs). Against a high-accuracy reference (Clarabel direct, tolerance
1e-10) it reports, per solver and subproblem: median and p90 time, iterations, status
counts, objective gap and constraint violation. Then whole plans with each SOCP solver.

``run(out, quick)`` writes results.md, results.json and time-vs-size plots (PNG) into
``out``; ``grasp-society compare-solvers`` and ``benchmarks/compare_solvers.py`` call it.
"""

from service.solver_comparison.collector import Collector, Row
from service.solver_comparison.instances import random_grasp, random_reach
from service.solver_comparison.lineup import REF, Lineup, plan_solvers, qp_lineup, socp_lineup
from service.solver_comparison.plots import plots
from service.solver_comparison.qp_rows import qp_rows
from service.solver_comparison.recorded import example_request, plan_states
from service.solver_comparison.report import markdown
from service.solver_comparison.runner import run
from service.solver_comparison.socp_rows import cone_violation, socp_rows
from service.solver_comparison.timing import ProblemCache, timed
from service.solver_comparison.whole_plans import PlanRow, whole_plans

__all__ = [
    "REF",
    "Collector",
    "Lineup",
    "PlanRow",
    "ProblemCache",
    "Row",
    "cone_violation",
    "example_request",
    "markdown",
    "plan_solvers",
    "plan_states",
    "plots",
    "qp_lineup",
    "qp_rows",
    "random_grasp",
    "random_reach",
    "run",
    "socp_lineup",
    "socp_rows",
    "timed",
    "whole_plans",
]

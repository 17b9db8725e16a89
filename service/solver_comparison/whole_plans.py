"""Whole plans of the examples with each SOCP solver: wall time, status, task error, wrench
rank and number of solves."""

from __future__ import annotations

import json
import time
from typing import TypedDict

from schemas.plan import PlanRequest
from service.planning import plan_problem
from service.settings import get_settings
from service.solver_comparison.recorded import example_request
from solvers.society.conditioning_agent import plan


class PlanRow(TypedDict):
    """One example planned with one solver; ``wall_ms`` [ms]."""

    example: str
    solver: str
    wall_ms: float
    status: str
    task_error: float
    rank: int
    solves: int


def whole_plans(names: list[str], socp: list[str]) -> list[PlanRow]:
    """Every example in ``names`` planned with every solver in ``socp``."""
    out: list[PlanRow] = []
    for name in names:
        req = example_request(name)
        for solver in socp:
            doc = json.loads(req.model_dump_json())
            doc["options"]["solver"] = solver
            problem = plan_problem(PlanRequest.model_validate(doc), get_settings().cache_dir)
            t0 = time.perf_counter()
            p = plan(problem)
            out.append(
                {
                    "example": name,
                    "solver": solver,
                    "wall_ms": 1e3 * (time.perf_counter() - t0),
                    "status": p.status,
                    "task_error": p.error.error,
                    "rank": p.metrics.wrench_rank,
                    "solves": p.solves,
                }
            )
    return out

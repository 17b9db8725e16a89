"""Analyses of a given grasp."""

from __future__ import annotations

from fastapi import APIRouter

from schemas.analysis import Analysis, AnalysisRequest
from service.deps import check_solver, run_locked
from service.json_bodies import StrictJSONRoute
from service.planning import run_analysis
from service.problems import PROBLEM_RESPONSES

router = APIRouter(
    route_class=StrictJSONRoute,
    prefix="/v1/analyses",
    tags=["analyses"],
    responses=PROBLEM_RESPONSES,
)


@router.post("", operation_id="create_analysis", response_model=Analysis)
async def create_analysis(req: AnalysisRequest) -> Analysis:
    """Rank, task error and vector, epsilon, conditioning and balancing forces of a grasp."""
    check_solver(req.options.solver)
    return await run_locked(run_analysis, req)

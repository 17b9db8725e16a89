"""Analyses of a given grasp."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool

from schemas.analysis import Analysis, AnalysisRequest
from service.deps import MODEL_LOCK
from service.problems import PROBLEM_RESPONSES

router = APIRouter(prefix="/v1/analyses", tags=["analyses"], responses=PROBLEM_RESPONSES)


def _locked(req: AnalysisRequest) -> Analysis:
    from service.convert import run_analysis

    with MODEL_LOCK:
        return run_analysis(req)


@router.post("", operation_id="create_analysis", response_model=Analysis)
async def create_analysis(req: AnalysisRequest) -> Analysis:
    """Rank, task error and vector, epsilon, conditioning and balancing forces of a grasp."""
    from service.routes.plans import check_solver

    check_solver(req.options.solver)
    return await run_in_threadpool(_locked, req)

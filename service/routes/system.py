"""Solvers and health."""

from __future__ import annotations

from importlib.metadata import version

from fastapi import APIRouter

from schemas.service import Health, Problem, SolverInfo
from service.deps import QP_SOLVERS, SOCP_SOLVERS, RunnerDep, StoreDep
from service.json_bodies import StrictJSONRoute
from service.problems import MEDIA
from service.store import StoreUnavailableError
from solvers.programs.cvx import installed

router = APIRouter(route_class=StrictJSONRoute, tags=["system"])


@router.get("/v1/solvers", operation_id="list_solvers", response_model=list[SolverInfo])
async def list_solvers() -> list[SolverInfo]:
    """Solvers by name: direct (prebuilt matrices, in place) and/or through cvxpy."""
    names = sorted(set(installed()) | {"clarabel", "osqp"})
    out = []
    for n in names:
        paths = (["direct"] if n in ("clarabel", "osqp") else []) + (
            ["cvxpy"] if n in installed() else []
        )
        kinds = (("socp", SOCP_SOLVERS), ("qp", QP_SOLVERS))
        problems = [k for k, members in kinds if n in members]
        out.append(SolverInfo(name=n, paths=paths, problems=problems))  # type: ignore[arg-type]
    return out


@router.get(
    "/healthz",
    operation_id="health",
    response_model=Health,
    responses={
        503: {"model": Problem, "content": {MEDIA: {}}, "description": "the plan store is broken"}
    },
)
async def health(store: StoreDep, runner: RunnerDep) -> Health:
    """``ok``; ``warming`` while the bundled hands' workspace models are built (plans that
    need them wait, and the build is not charged to their deadlines); 503 when the plan
    store's file was removed, replaced or made read-only."""
    why = store.problem()
    if why is not None:
        raise StoreUnavailableError(why)
    return Health(
        status="warming" if runner.workspaces.warming else "ok", version=version("grasp-society")
    )

"""Solvers and health."""

from __future__ import annotations

from importlib.metadata import version

from fastapi import APIRouter

from schemas.service import Health, SolverInfo
from solvers.programs.cvx import installed

router = APIRouter(tags=["system"])

SOCP = {"clarabel", "scs", "ecos", "mosek", "cvxopt", "gurobi", "copt"}
QP = SOCP | {"osqp", "highs", "piqp", "proxqp", "daqp", "qoco"}


@router.get("/v1/solvers", operation_id="list_solvers", response_model=list[SolverInfo])
async def list_solvers() -> list[SolverInfo]:
    """Solvers by name: direct (prebuilt matrices, in place) and/or through cvxpy."""
    names = sorted(set(installed()) | {"clarabel", "osqp"})
    out = []
    for n in names:
        paths = (["direct"] if n in ("clarabel", "osqp") else []) + (
            ["cvxpy"] if n in installed() else []
        )
        problems = [k for k, members in (("socp", SOCP), ("qp", QP)) if n in members]
        out.append(SolverInfo(name=n, paths=paths, problems=problems))  # type: ignore[arg-type]
    return out


@router.get("/healthz", operation_id="health", response_model=Health)
async def health() -> Health:
    return Health(status="ok", version=version("grasp-society"))

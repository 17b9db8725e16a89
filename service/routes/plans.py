"""Plans: create (synchronously, or as a job with ``Prefer: respond-async``), fetch, cancel,
command packets, figure."""

from __future__ import annotations

from typing import Annotated, Literal, cast

from fastapi import APIRouter, Header, Query, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse, PlainTextResponse

from robot_models.registry import load_arm, load_hand
from schemas.commands import Commands
from schemas.plan import Plan, PlanRequest
from schemas.service import Job
from service.deps import MODEL_LOCK, RunnerDep, StoreDep, WriteAccess
from service.problems import PROBLEM_RESPONSES, ProblemError
from service.store import JobRow

router = APIRouter(prefix="/v1/plans", tags=["plans"], responses=PROBLEM_RESPONSES)


def _location(plan_id: str) -> str:
    return f"/v1/plans/{plan_id}"


def _job(row: JobRow) -> Job:
    state = cast(Literal["queued", "running", "done", "failed", "cancelled"], row.state)
    return Job(id=row.id, state=state, location=_location(row.id), detail=row.detail)


def check_solver(name: str) -> None:
    """A solver name must be one this installation can run (422 listing them otherwise)."""
    from solvers.programs.cvx import installed

    known = sorted(set(installed()) | {"clarabel", "osqp"})
    if name.lower() not in known:
        raise ProblemError(
            422,
            "Unknown solver",
            f"solver {name!r} is not installed; installed: {', '.join(known)}",
            "/problems/unknown-solver",
        )


def _check(req: PlanRequest) -> None:
    """Names the request uses must exist (422 otherwise), before any worker starts."""
    check_solver(req.options.solver)
    if req.hand is not None:
        hand = load_hand(req.hand)
        for f in req.fingers:
            hand.finger(f)
    if req.arm is not None:
        load_arm(req.arm)


def _done(row: JobRow) -> Response:
    assert row.plan is not None  # stored as validated Plan JSON: served as it is
    return Response(
        row.plan,
        status_code=201,
        media_type="application/json",
        headers={"Location": _location(row.id)},
    )


def _failure(row: JobRow) -> ProblemError:
    if row.state == "cancelled":
        return ProblemError(410, "Plan cancelled", row.detail, "/problems/cancelled")
    deadline = "deadline" in (row.detail or "")
    return ProblemError(
        504 if deadline else 500, "Plan failed", row.detail, "/problems/plan-failed"
    )


@router.post(
    "",
    operation_id="create_plan",
    status_code=201,
    dependencies=[WriteAccess],
    responses={
        201: {"model": Plan, "description": "the plan (Location: its URL)"},
        202: {"model": Job, "description": "a job to poll (respond-async)"},
    },
)
async def create_plan(
    req: PlanRequest,
    store: StoreDep,
    runner: RunnerDep,
    prefer: Annotated[str | None, Header()] = None,
) -> Response:
    """Plan a grasp. Identical requests give the same plan id (plans are deterministic)."""
    from service.convert import plan_id

    _check(req)
    pid = plan_id(req)
    row = store.get(pid)
    asynchronous = prefer is not None and "respond-async" in prefer.lower()
    if row is not None and row.state == "done":
        return _done(row)
    if row is None or not runner.running(pid):
        store.create(pid, req.model_dump_json())
        task = runner.submit(pid, req.model_dump_json(), req.options.deadline_s)
    else:
        task = None
    if asynchronous or task is None:
        row = store.get(pid)
        assert row is not None
        return JSONResponse(
            _job(row).model_dump(), status_code=202, headers={"Location": _location(pid)}
        )
    await task
    row = store.get(pid)
    assert row is not None
    if row.state != "done":
        raise _failure(row)
    return _done(row)


@router.get(
    "/{plan_id}",
    operation_id="get_plan",
    responses={
        200: {"model": Plan, "description": "the plan"},
        202: {"model": Job, "description": "still queued or running"},
    },
)
async def get_plan(plan_id: str, store: StoreDep) -> Response:
    row = store.get(plan_id)
    if row is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    if row.state == "done":
        assert row.plan is not None
        return Response(row.plan, media_type="application/json")
    if row.state in ("queued", "running"):
        return JSONResponse(
            _job(row).model_dump(), status_code=202, headers={"Location": _location(plan_id)}
        )
    raise _failure(row)


@router.delete(
    "/{plan_id}", operation_id="delete_plan", response_model=Job, dependencies=[WriteAccess]
)
async def delete_plan(plan_id: str, store: StoreDep, runner: RunnerDep) -> Job:
    """Cancel a queued or running plan (its worker is stopped); a finished plan stays."""
    row = store.get(plan_id)
    if row is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    if row.state in ("queued", "running"):
        runner.cancel(plan_id)
        row = store.get(plan_id)
        assert row is not None
    return _job(row)


def _plan_of(store: StoreDep, plan_id: str) -> tuple[Plan, PlanRequest]:
    row = store.get(plan_id)
    if row is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    if row.state != "done" or row.plan is None:
        raise ProblemError(409, "Plan not ready", f"plan {plan_id!r} is {row.state}")
    return Plan.model_validate_json(row.plan), PlanRequest.model_validate_json(row.request)


@router.get(
    "/{plan_id}/commands",
    operation_id="get_plan_commands",
    response_model=Commands,
    responses={
        200: {
            "content": {"text/plain": {}},
            "description": "JSON packets, or a VAL II program (format=val2)",
        }
    },
)
async def get_plan_commands(
    plan_id: str,
    store: StoreDep,
    format: Annotated[Literal["json", "val2"], Query()] = "json",
    arm: Annotated[str | None, Query(max_length=64)] = None,
) -> Response:
    """Arm and hand command packets; the arm is the request's (PUMA 560 if it named none)."""
    from service.convert import commands_out
    from service.val2 import program

    plan, req = _plan_of(store, plan_id)
    arm_name = arm or req.arm or "puma560"
    load_arm(arm_name)  # 422 for an unknown arm
    with MODEL_LOCK:
        commands, approach = await run_in_threadpool(commands_out, plan, arm_name)
    if format == "val2":
        if commands.arm is None or approach is None:
            raise ProblemError(409, "No arm motion", "the plan has no hand pose")
        return PlainTextResponse(program(plan.id, commands.arm, approach))
    return JSONResponse(commands.model_dump(mode="json"))


@router.get(
    "/{plan_id}/figure.png",
    operation_id="get_plan_figure",
    responses={200: {"content": {"image/png": {}}, "description": "the figure"}},
    response_class=Response,
)
async def get_plan_figure(plan_id: str, store: StoreDep) -> Response:
    from service.figures import render

    plan, req = _plan_of(store, plan_id)
    with MODEL_LOCK:
        png = await run_in_threadpool(render, req, plan, plan_id)
    return Response(png, media_type="image/png")

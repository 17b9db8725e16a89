"""Plans: create (synchronously, or as a job with ``Prefer: respond-async``), fetch, cancel,
command packets, figure."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal, cast

from fastapi import APIRouter, Header, Query, Response
from fastapi.responses import JSONResponse, PlainTextResponse

from robot_models.registry import load_arm
from schemas.commands import Commands
from schemas.frames import Frames
from schemas.plan import Plan, PlanRequest
from schemas.service import Job, Problem
from service import planning
from service.deps import (
    ModelPoolDep,
    RunnerDep,
    StoreDep,
    WriteAccess,
    check_plan_models,
    check_plan_request,
)
from service.errors import FAILURE_STATUS, FailureKind
from service.json_bodies import StrictJSONRoute
from service.mappers.commands import hand_commands_of, stored_hand_commands
from service.problems import MEDIA, PROBLEM_RESPONSES, ProblemError
from service.store import JobRow, Store

UNAVAILABLE: dict[int | str, dict[str, object]] = {
    503: {
        "model": Problem,
        "content": {MEDIA: {}},
        "description": "the plan store is broken, or too many plans are queued (Retry-After)",
        "headers": {"Retry-After": {"schema": {"type": "integer"}, "description": "[s]"}},
    }
}
PLAN_FAILED: dict[int | str, dict[str, object]] = {
    410: {"model": Problem, "content": {MEDIA: {}}, "description": "the plan was cancelled"},
    504: {"model": Problem, "content": {MEDIA: {}}, "description": "past its deadline"},
}
router = APIRouter(
    route_class=StrictJSONRoute,
    prefix="/v1/plans",
    tags=["plans"],
    responses={**PROBLEM_RESPONSES, **UNAVAILABLE},
)


def _location(plan_id: str) -> str:
    return f"/v1/plans/{plan_id}"


def _row(store: Store, plan_id: str) -> JobRow:
    row = store.get(plan_id)
    if row is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    return row


def _job(row: JobRow) -> Job:
    state = cast(Literal["queued", "running", "done", "failed", "cancelled"], row.state)
    return Job(id=row.id, state=state, location=_location(row.id), detail=row.detail)


POLL_AFTER_S = 1  # [s] the Retry-After of a 202: when to poll the job again


def _accepted(row: JobRow) -> JSONResponse:
    """202: the job to poll (Location), and when (Retry-After)."""
    return JSONResponse(
        _job(row).model_dump(),
        status_code=202,
        headers={"Location": _location(row.id), "Retry-After": str(POLL_AFTER_S)},
    )


ACCEPTED_HEADERS = {
    "Location": {"schema": {"type": "string"}, "description": "the plan's URL, to poll"},
    "Retry-After": {"schema": {"type": "integer"}, "description": "[s] poll again after"},
}


def _created(plan_id: str, plan_json: str) -> Response:
    """201: the plan, stored as validated Plan JSON and served as it is."""
    return Response(
        plan_json,
        status_code=201,
        media_type="application/json",
        headers={"Location": _location(plan_id)},
    )


def _failure(row: JobRow) -> ProblemError:
    if row.state == "cancelled":
        return ProblemError(410, "Plan cancelled", row.detail, "/problems/cancelled")
    status = FAILURE_STATUS[row.failure or FailureKind.INTERNAL]
    return ProblemError(status, "Plan failed", row.detail, "/problems/plan-failed")


@router.post(
    "",
    operation_id="create_plan",
    status_code=201,
    dependencies=[WriteAccess],
    responses={
        201: {"model": Plan, "description": "the plan (Location: its URL)"},
        202: {
            "model": Job,
            "description": "a job to poll (respond-async)",
            "headers": ACCEPTED_HEADERS,
        },
        **PLAN_FAILED,
    },
)
async def create_plan(
    req: PlanRequest,
    store: StoreDep,
    runner: RunnerDep,
    prefer: Annotated[str | None, Header()] = None,
) -> Response:
    """Plan a grasp. Identical requests give the same plan id (plans are deterministic); a
    request identical to one being planned waits for that plan (or, async, gets its job)."""
    check_plan_request(req)
    request_json = req.model_dump_json()
    pid = planning.plan_id(request_json, planning.model_identity(req))
    row = store.get(pid)
    if row is not None and row.state == "done" and row.plan is not None:
        return _created(pid, row.plan)
    task = runner.task(pid)
    if task is None:
        runner.admit()
        store.create(pid, request_json)
        task = runner.submit(pid, request_json, req.options.deadline_s, req.hand, req.fingers)
    if prefer is not None and "respond-async" in prefer.lower():
        return _accepted(_row(store, pid))
    await runner.wait(task)
    row = _row(store, pid)
    if row.state != "done" or row.plan is None:
        raise _failure(row)
    return _created(pid, row.plan)


@router.get(
    "/{plan_id}",
    operation_id="get_plan",
    responses={
        200: {"model": Plan, "description": "the plan"},
        202: {"model": Job, "description": "still queued or running", "headers": ACCEPTED_HEADERS},
        **PLAN_FAILED,
    },
)
async def get_plan(plan_id: str, store: StoreDep) -> Response:
    row = _row(store, plan_id)
    if row.state == "done" and row.plan is not None:
        return Response(row.plan, media_type="application/json")
    if row.state in ("queued", "running"):
        return _accepted(row)
    raise _failure(row)


@router.delete(
    "/{plan_id}", operation_id="delete_plan", response_model=Job, dependencies=[WriteAccess]
)
async def delete_plan(plan_id: str, store: StoreDep, runner: RunnerDep) -> Job:
    """Cancel a queued or running plan (its worker is stopped); a finished plan stays."""
    row = _row(store, plan_id)
    if row.state in ("queued", "running"):
        runner.cancel(plan_id)
        row = _row(store, plan_id)
    return _job(row)


def _stored(store: Store, plan_id: str) -> tuple[JobRow, str]:
    """A done plan's row and its JSON (404, 409 otherwise)."""
    row = _row(store, plan_id)
    if row.state != "done" or row.plan is None:
        raise ProblemError(409, "Plan not ready", f"plan {plan_id!r} is {row.state}")
    return row, row.plan


@dataclass(frozen=True)
class _PacketsOut:
    commands: dict[str, object]  # the Commands JSON
    val2: str | None  # the VAL II program; None: the plan has no arm motion
    kept: str | None  # hand packets built now for a plan stored before they were kept


def _packets(
    plan_json: str, commands_json: str | None, arm_name: str | None, frames: Frames | None = None
) -> _PacketsOut:
    """In a model process: the stored plan's packets for the arm."""
    from service.val2 import program

    plan = Plan.model_validate_json(plan_json)
    kept = None
    if commands_json is None:  # a plan stored before packets were kept beside it
        hand = planning.legacy_hand_commands(plan)
        kept = stored_hand_commands(hand)
    else:
        hand = hand_commands_of(commands_json)
    p = planning.packets(plan, hand, arm_name, frames)
    val2 = (
        None
        if p.arm is None or p.approach_flange is None
        else program(plan.id, p.arm, p.approach_flange)
    )
    return _PacketsOut(p.commands.model_dump(mode="json"), val2, kept)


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
    models: ModelPoolDep,
    format: Annotated[Literal["json", "val2"], Query()] = "json",
    arm: Annotated[str | None, Query(max_length=64)] = None,
) -> Response:
    """Arm and hand command packets; the arm is the query's, else the request's (an unknown
    arm: 422); with neither, no arm packet (``arm`` is null) and no VAL II program (409).
    The arm's packet uses the request's frames (base pose, hand mount, approach)."""
    row, plan_json = _stored(store, plan_id)
    req = PlanRequest.model_validate_json(row.request)
    arm_name = arm or req.arm
    if arm_name is not None:
        load_arm(arm_name)  # checked here: the model process trusts it
    out = await models.run(_packets, plan_json, row.commands, arm_name, req.frames)
    if out.kept is not None:
        store.set_commands(row.id, out.kept)
    if format == "val2":
        if arm_name is None:
            raise ProblemError(
                409, "No arm", "the plan's request names no arm: ask for one with ?arm=NAME"
            )
        if out.val2 is None:
            raise ProblemError(409, "No arm motion", "the plan has no hand pose")
        return PlainTextResponse(out.val2)
    return JSONResponse(out.commands)


def _figure(plan_json: str, request_json: str, plan_id: str) -> bytes:
    from service.figures import render

    plan = Plan.model_validate_json(plan_json)
    return render(PlanRequest.model_validate_json(request_json), plan, plan_id)


@router.get(
    "/{plan_id}/figure.png",
    operation_id="get_plan_figure",
    responses={
        200: {
            "content": {"image/png": {"schema": {"type": "string", "format": "binary"}}},
            "description": "the figure",
        }
    },
    response_class=Response,
)
async def get_plan_figure(plan_id: str, store: StoreDep, models: ModelPoolDep) -> Response:
    row, plan_json = _stored(store, plan_id)
    check_plan_models(plan_id, row.request)
    png = await models.run(_figure, plan_json, row.request, plan_id)
    return Response(png, media_type="image/png")

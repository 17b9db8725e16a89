"""Simulations of a stored plan in physics (the Actuation agent): create (a job like plans:
synchronous, or ``Prefer: respond-async``), fetch one, list a plan's. A simulation is
persisted with its plan; the same plan and options give the same simulation id (and, the
physics being deterministic, the same result, served from the store)."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Body, Header, Response
from fastapi.responses import JSONResponse

from schemas.plan import Plan, PlanRequest
from schemas.service import Job, Problem
from schemas.simulation import Simulation, SimulationOptions, SimulationRequest
from service.deps import ModelPoolDep, StoreDep, WriteAccess, check_plan_models
from service.json_bodies import StrictJSONRoute
from service.mappers.commands import hand_commands_of
from service.model_pool import ModelProcessError
from service.problems import MEDIA, PROBLEM_RESPONSES, ProblemError
from service.simulation import plan_hand_commands, run_simulation, simulation_id
from service.store import SimulationRow, Store

router = APIRouter(
    route_class=StrictJSONRoute,
    prefix="/v1/plans",
    tags=["simulations"],
    responses=PROBLEM_RESPONSES,
)
_TASKS: dict[str, asyncio.Task[None]] = {}  # running in this process, by simulation id
FAILED: dict[int | str, dict[str, object]] = {
    503: {"model": Problem, "content": {MEDIA: {}}, "description": "the simulation failed"}
}


def _location(plan_id: str, sim_id: str) -> str:
    return f"/v1/plans/{plan_id}/simulations/{sim_id}"


def _simulate(request_json: str, plan_json: str, commands_json: str | None, options: str) -> str:
    """In a model process: the plan executed in physics, as Simulation JSON."""
    plan = Plan.model_validate_json(plan_json)
    hand = plan_hand_commands(plan) if commands_json is None else hand_commands_of(commands_json)
    req = PlanRequest.model_validate_json(request_json)
    opts = SimulationOptions.model_validate_json(options)
    return run_simulation(req, plan, hand, opts).model_dump_json()


async def _run(
    store: Store, models: ModelPoolDep, sim_id: str, args: tuple[str, str, str | None, str]
) -> None:
    try:
        result = await models.run(_simulate, *args)
    except ProblemError as exc:  # the model process died
        store.set_simulation(sim_id, "failed", None, exc.detail or exc.title)
    except ModelProcessError as exc:  # a failed job, never a 500
        store.set_simulation(sim_id, "failed", None, f"the simulation failed: {exc.message}")
    except Exception as exc:
        store.set_simulation(sim_id, "failed", None, f"the simulation failed: {exc}")
    else:
        store.set_simulation(sim_id, "done", result)
    finally:
        _TASKS.pop(sim_id, None)


def _job(row: SimulationRow) -> JSONResponse:
    job = Job(
        id=row.id,
        state="running" if row.state == "running" else "failed",
        location=_location(row.plan_id, row.id),
        detail=row.detail,
    )
    return JSONResponse(job.model_dump(), status_code=202, headers={"Location": job.location})


def _served(row: SimulationRow, status: int = 200) -> Response:
    if row.state == "done" and row.result is not None:
        headers = {"Location": _location(row.plan_id, row.id)}
        return Response(row.result, status, media_type="application/json", headers=headers)
    if row.state == "running" and row.id in _TASKS:
        return _job(row)
    detail = row.detail or "the server stopped during the simulation"
    raise ProblemError(503, "Simulation failed", detail, "/problems/simulation-failed")


@router.post(
    "/{plan_id}/simulations",
    operation_id="create_simulation",
    status_code=201,
    dependencies=[WriteAccess],
    responses={
        201: {"model": Simulation, "description": "the simulation (Location: its URL)"},
        202: {"model": Job, "description": "a job to poll (respond-async)"},
        **FAILED,
    },
)
async def create_simulation(
    plan_id: str,
    store: StoreDep,
    models: ModelPoolDep,
    body: Annotated[SimulationRequest | None, Body()] = None,
    prefer: Annotated[str | None, Header()] = None,
) -> Response:
    """Execute the plan's hand packets in MuJoCo: open, approach, guarded close, squeeze,
    settle, then a push along each of +-x, +-y, +-z; held or not under the thresholds."""
    row = store.get(plan_id)
    if row is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    if row.state != "done" or row.plan is None:
        raise ProblemError(409, "Plan not ready", f"plan {plan_id!r} is {row.state}")
    check_plan_models(plan_id, row.request)
    options = (body or SimulationRequest()).options
    sim_id = simulation_id(plan_id, options)
    sim = store.get_simulation(sim_id)
    if sim is None or sim.state == "failed" or (sim.state == "running" and sim_id not in _TASKS):
        opts = options.model_dump_json()
        store.create_simulation(sim_id, plan_id, opts)
        args = (row.request, row.plan, row.commands, opts)
        _TASKS[sim_id] = asyncio.create_task(_run(store, models, sim_id, args))
    task = _TASKS.get(sim_id)
    if task is not None:
        if prefer is not None and "respond-async" in prefer.lower():
            return _job(_sim(store, plan_id, sim_id))
        await asyncio.shield(task)
    return _served(_sim(store, plan_id, sim_id), 201)


def _sim(store: Store, plan_id: str, sim_id: str) -> SimulationRow:
    sim = store.get_simulation(sim_id)
    if sim is None or sim.plan_id != plan_id:
        raise ProblemError(404, "No such simulation", f"plan {plan_id!r} has no {sim_id!r}")
    return sim


@router.get(
    "/{plan_id}/simulations/{sim_id}",
    operation_id="get_simulation",
    responses={
        200: {"model": Simulation, "description": "the simulation"},
        202: {"model": Job, "description": "still running"},
        **FAILED,
    },
)
async def get_simulation(plan_id: str, sim_id: str, store: StoreDep) -> Response:
    return _served(_sim(store, plan_id, sim_id))


@router.get(
    "/{plan_id}/simulations", operation_id="list_simulations", response_model=list[Simulation]
)
async def list_simulations(plan_id: str, store: StoreDep) -> Response:
    """The plan's finished simulations, oldest first."""
    if store.get(plan_id) is None:
        raise ProblemError(404, "No such plan", f"no plan {plan_id!r}")
    done = [s.result for s in store.simulations_of(plan_id) if s.state == "done" and s.result]
    return Response(f"[{','.join(done)}]", media_type="application/json")

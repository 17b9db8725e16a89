"""What routes share: the heavy objects the lifespan created (injected), the checks a request
passes before any work starts, and the one way to run model code off the event loop."""

from __future__ import annotations

import hmac
import threading
from collections.abc import Callable
from typing import Annotated, ParamSpec, TypeVar

from fastapi import Depends, Header, Request
from fastapi.concurrency import run_in_threadpool

from robot_models.errors import UnknownModelError
from robot_models.object_registry import object_specs
from robot_models.registry import load_arm
from schemas.objects import MeshObject, ObjectModel
from schemas.plan import PlanRequest
from service.grasping import check_end_effector
from service.jobs import JobRunner
from service.model_pool import ModelPool
from service.planning import check_fingers, model_identity, plan_id
from service.problems import ProblemError
from service.settings import Settings
from service.store import Store
from solvers.programs.cvx import installed

P = ParamSpec("P")
R = TypeVar("R")

# Pinocchio data inside loaded models is not thread-safe: model work takes turns. The lock is
# taken in the worker thread (run_locked), never on the event loop: held across an await it
# would block the loop for the next request that waits on it.
MODEL_LOCK = threading.Lock()


async def run_locked(fn: Callable[P, R], *args: P.args, **kwargs: P.kwargs) -> R:
    """``fn(*args, **kwargs)`` in the thread pool, holding MODEL_LOCK there."""

    def locked() -> R:
        with MODEL_LOCK:
            return fn(*args, **kwargs)

    return await run_in_threadpool(locked)


# --- checks ---------------------------------------------------------------------------------


# The solvers that solve second-order cone programs (the plans' and analyses' task error and
# capability subproblems are), and those that solve QPs, by name.
SOCP_SOLVERS = frozenset({"clarabel", "scs", "ecos", "mosek", "cvxopt", "gurobi", "copt"})
QP_SOLVERS = SOCP_SOLVERS | {"osqp", "highs", "piqp", "proxqp", "daqp", "qoco"}


def check_solver(name: str) -> None:
    """A solver name must be one this installation can run and one that solves the
    second-order cone programs a plan and an analysis pose (422 listing them otherwise)."""
    known = sorted(set(installed()) | {"clarabel", "osqp"})
    if name.lower() not in known:
        raise ProblemError(
            422,
            "Unknown solver",
            f"solver {name!r} is not installed; installed: {', '.join(known)}",
            "/problems/unknown-solver",
        )
    if name.lower() not in SOCP_SOLVERS:
        able = [k for k in known if k in SOCP_SOLVERS]
        raise ProblemError(
            422,
            "Solver cannot solve cones",
            f"solver {name!r} does not solve second-order cone programs, which the task "
            f"error and capability subproblems are; installed ones that do: {', '.join(able)}",
            "/problems/unknown-solver",
        )


def check_object(obj: ObjectModel) -> None:
    """A mesh object over HTTP names a stored mesh that exists (422 otherwise): a file
    ``path`` is the command line's."""
    if not isinstance(obj, MeshObject):
        return
    if obj.path is not None:
        raise ProblemError(
            422,
            "Mesh file path",
            "a mesh object's path is for the command line: upload the mesh "
            "(POST /v1/models/objects) and give its name",
            "/problems/invalid-model-input",
        )
    known = object_specs()
    if obj.name not in known:
        raise UnknownModelError("object", str(obj.name), list(known))


def check_plan_request(req: PlanRequest) -> None:
    """Names the request uses must exist (422 otherwise), before any worker starts: its
    solver, object, hand and fingers, and arm. The worker trusts this check."""
    check_solver(req.options.solver)
    check_object(req.object)
    check_fingers(req)
    if req.arm is not None:
        load_arm(req.arm)
    check_end_effector(req)


def check_plan_models(pid: str, request_json: str) -> PlanRequest:
    """A stored plan's request, its stored mesh (if it names one) still the one the plan
    was made on: 409 when it was deleted or replaced since, before anything is drawn,
    exported or simulated from the plan (the plan id holds the mesh's digest)."""
    req = PlanRequest.model_validate_json(request_json)
    identity = model_identity(req)
    if identity and plan_id(request_json, identity) != pid:
        name = getattr(req.object, "name", None)
        raise ProblemError(
            409,
            "Object changed",
            f"the stored object {name!r} plan {pid!r} was made on has been deleted or "
            "replaced since; plan again",
            "/problems/object-changed",
        )
    return req


# --- injected objects -----------------------------------------------------------------------
# ``async``: FastAPI runs a plain function dependency in its thread pool, a thread hop per
# dependency per request (about a millisecond each under load); these only read app.state.


async def _store(request: Request) -> Store:
    return request.app.state.store


async def _runner(request: Request) -> JobRunner:
    return request.app.state.runner


async def _models(request: Request) -> ModelPool:
    return request.app.state.models


async def _settings(request: Request) -> Settings:
    return request.app.state.settings


async def require_key(request: Request, x_api_key: Annotated[str | None, Header()] = None) -> None:
    """When the setting ``api_key`` is set, a write needs it in ``X-API-Key`` (401 else)."""
    expected = request.app.state.settings.api_key
    if expected is None:
        return
    if x_api_key is None or not hmac.compare_digest(
        x_api_key.encode(), expected.get_secret_value().encode()
    ):
        raise ProblemError(
            401,
            "Unauthorized",
            "this route needs a valid X-API-Key header",
            "/problems/unauthorized",
        )


WriteAccess = Depends(require_key)
StoreDep = Annotated[Store, Depends(_store)]
RunnerDep = Annotated[JobRunner, Depends(_runner)]
ModelPoolDep = Annotated[ModelPool, Depends(_models)]
SettingsDep = Annotated[Settings, Depends(_settings)]

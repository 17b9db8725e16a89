"""The FastAPI application, created by a factory; heavy objects live in the lifespan."""

from __future__ import annotations

import gc
import importlib
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from fastapi.routing import APIRoute

from robot_models.registry import add_spec_dir, arm_entries, hand_entries, load_arm, load_hand
from service import problems
from service.jobs import JobRunner, QueueFullError
from service.limits import BodyLimit
from service.model_pool import ModelPool
from service.routes import analyses, grasps, models, objects, plans, simulations, system, views
from service.settings import Settings, get_settings, uploads_folder
from service.store import Store, StoreUnavailableError

MODEL_PROCESSES = 2  # figures and command packets drawn at once


def _operation_id(route: APIRoute) -> str:
    return route.operation_id or route.name


def _install_unavailable(app: FastAPI) -> None:
    """503 problems: a full queue (with Retry-After) and a broken store."""

    @app.exception_handler(QueueFullError)
    async def _full(request: Request, exc: QueueFullError) -> JSONResponse:
        r = problems.problem_response(
            503, "Too many plans", str(exc), request, "/problems/queue-full"
        )
        r.headers["Retry-After"] = str(exc.retry_after_s)
        return r

    @app.exception_handler(StoreUnavailableError)
    async def _store(request: Request, exc: StoreUnavailableError) -> JSONResponse:
        return problems.problem_response(
            503, "Plan store unavailable", str(exc), request, "/problems/store-unavailable"
        )


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store(settings.database)
        store.recover()
        uploads = uploads_folder(settings)
        uploads.mkdir(parents=True, exist_ok=True)
        add_spec_dir(uploads)
        # The models every route may touch, loaded once (the registry caches them).
        for name, entry in hand_entries().items():
            if entry.available:
                load_hand(name)
        for name, entry in arm_entries().items():
            if entry.available:
                load_arm(name)
        # The library imports osqp on its first OSQP solve (solvers/programs/lazy.py): here
        # at start-up instead, so that no request in this process pays that first import.
        importlib.import_module("osqp")
        app.state.settings = settings
        app.state.store = store
        app.state.runner = JobRunner(store, settings)
        await app.state.runner.start()
        # What is loaded now lives as long as the server: a full garbage collection no longer
        # walks it (about 150 000 objects, 0.1 s: a stall of every request).
        gc.collect()
        gc.freeze()
        app.state.models = ModelPool(MODEL_PROCESSES, uploads)
        if settings.warm_up:  # the bundled hands' workspace models, in the background
            app.state.runner.workspaces.start_warm_up()
        try:
            yield
        finally:
            await app.state.runner.shutdown()
            app.state.models.shutdown()
            store.close()

    app = FastAPI(
        title="grasp-society",
        summary="Grasp plans after Grupen & Henderson's Manipulation Society",
        version="0.1.0",
        lifespan=lifespan,
        generate_unique_id_function=_operation_id,
        docs_url=None,  # served by views.install with local Swagger UI assets
    )
    problems.install(app)
    _install_unavailable(app)
    routers = (plans.router, simulations.router, grasps.router, analyses.router)
    for r in (*routers, models.router, system.router):
        app.include_router(r)
    app.include_router(objects.router)  # stored object meshes (issue 14)
    views.install(app)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    return app

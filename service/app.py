"""The FastAPI application, created by a factory; heavy objects live in the lifespan."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.routing import APIRoute

from robot_models.registry import add_spec_dir, arm_entries, hand_entries, load_arm, load_hand
from service import problems
from service.jobs import JobRunner
from service.limits import BodyLimit
from service.routes import analyses, models, plans, system
from service.settings import Settings, get_settings, uploads_folder
from service.store import Store


def _operation_id(route: APIRoute) -> str:
    return route.operation_id or route.name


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
        app.state.settings = settings
        app.state.store = store
        app.state.runner = JobRunner(store, settings)
        try:
            yield
        finally:
            await app.state.runner.shutdown()
            store.close()

    app = FastAPI(
        title="grasp-society",
        summary="Grasp plans after Grupen & Henderson's Manipulation Society",
        version="0.1.0",
        lifespan=lifespan,
        generate_unique_id_function=_operation_id,
    )
    problems.install(app)
    for r in (plans.router, analyses.router, models.router, system.router):
        app.include_router(r)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    return app

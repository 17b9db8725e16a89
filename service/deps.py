"""Dependencies: the heavy shared objects the lifespan created, injected into routes."""

from __future__ import annotations

import hmac
import threading
from typing import Annotated

from fastapi import Depends, Header, Request

from service.jobs import JobRunner
from service.settings import Settings
from service.store import Store

# Pinocchio data inside loaded models is not thread-safe: analyses take turns.
MODEL_LOCK = threading.Lock()


def _store(request: Request) -> Store:
    return request.app.state.store


def _runner(request: Request) -> JobRunner:
    return request.app.state.runner


def _settings(request: Request) -> Settings:
    return request.app.state.settings


def require_key(request: Request, x_api_key: Annotated[str | None, Header()] = None) -> None:
    """When the setting ``api_key`` is set, a write needs it in ``X-API-Key`` (401 else)."""
    expected = request.app.state.settings.api_key
    if expected is None:
        return
    if x_api_key is None or not hmac.compare_digest(
        x_api_key.encode(), expected.get_secret_value().encode()
    ):
        from service.problems import ProblemError

        raise ProblemError(
            401,
            "Unauthorized",
            "this route needs a valid X-API-Key header",
            "/problems/unauthorized",
        )


WriteAccess = Depends(require_key)
StoreDep = Annotated[Store, Depends(_store)]
RunnerDep = Annotated[JobRunner, Depends(_runner)]
SettingsDep = Annotated[Settings, Depends(_settings)]

"""Dependencies: the heavy shared objects the lifespan created, injected into routes."""

from __future__ import annotations

import threading
from typing import Annotated

from fastapi import Depends, Request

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


StoreDep = Annotated[Store, Depends(_store)]
RunnerDep = Annotated[JobRunner, Depends(_runner)]
SettingsDep = Annotated[Settings, Depends(_settings)]

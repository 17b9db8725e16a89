"""Wire types of the service itself: jobs, problems (RFC 9457), model and solver listings."""

from __future__ import annotations

from typing import Literal

from schemas.common import WireModel


class Job(WireModel):
    """An asynchronous plan: poll ``location`` until ``state`` is done (then it is the plan)."""

    id: str
    state: Literal["queued", "running", "done", "failed", "cancelled"]
    location: str
    detail: str | None = None


class InvalidParam(WireModel):
    name: str
    reason: str


class Problem(WireModel):
    """RFC 9457 problem details (``application/problem+json``)."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str | None = None
    instance: str | None = None
    invalid_params: list[InvalidParam] | None = None


class FingerInfo(WireModel):
    name: str
    tip_frame: str
    tip_radius: float
    joints: list[str]


class HandInfo(WireModel):
    name: str
    source: str
    available: bool
    description: str
    palm_frame: str
    force_limit: float
    fingers: list[FingerInfo] | None = None


class ArmInfo(WireModel):
    name: str
    source: str
    available: bool
    description: str
    joints: list[str] | None = None


class SolverInfo(WireModel):
    name: str
    paths: list[Literal["direct", "cvxpy"]]
    problems: list[Literal["socp", "qp"]]


class Health(WireModel):
    status: Literal["ok"]
    version: str

"""The service's typed errors, and the kinds of failure a plan job ends with.

A plan runs in a worker process; what went wrong crosses back as a ``FailureKind`` with a
one-line message (never as a string to search), is stored with the job, and the route maps
the kind to the HTTP status (``FAILURE_STATUS``).
"""

from __future__ import annotations

from enum import StrEnum

from robot_models.errors import RobotModelError
from solvers.errors import SolversError


class InvalidRequestError(Exception):
    """A request that passed its schema but that the planner cannot take."""


class FailureKind(StrEnum):
    INVALID_REQUEST = "invalid_request"  # the planner refused the request's input
    DEADLINE = "deadline"  # the worker ran past the deadline (and its grace): stopped
    INTERNAL = "internal"  # an unexpected error in the worker
    WORKER_DIED = "worker_died"  # the worker (or the server with it) stopped mid-job


FAILURE_STATUS: dict[FailureKind, int] = {
    FailureKind.INVALID_REQUEST: 422,
    FailureKind.DEADLINE: 504,
    FailureKind.INTERNAL: 500,
    FailureKind.WORKER_DIED: 500,
}


def failure_kind(exc: BaseException) -> FailureKind:
    """The kind of an exception raised while planning: bad input, or an internal error (a
    pydantic ValidationError too: the request was parsed before, so it is a wire model that
    failed to build from a result)."""
    if isinstance(exc, RobotModelError | SolversError | InvalidRequestError):
        return FailureKind.INVALID_REQUEST
    return FailureKind.INTERNAL

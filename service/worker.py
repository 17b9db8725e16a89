"""The planning worker: a long-lived process that plans one request at a time (``serve``),
keeping the hands and workspace models it has loaded, so that a plan pays for neither a
process start nor a model load; a deadline or a cancel still stops it hard (the job runner
kills the process and starts another). Each task is answered with one message: ``Planned``
(the plan and its hand's packets, JSON) or ``Failed`` (the kind of failure and a one-line
reason)."""

from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from service.errors import FailureKind, InvalidRequestError, failure_kind


@dataclass(frozen=True)
class Planned:
    plan: str  # the wire Plan, JSON
    commands: str  # the hand's packets, JSON (null: none)


@dataclass(frozen=True)
class Failed:
    kind: FailureKind
    detail: str


MAX_DETAIL = 500  # [characters] of a failure's reason


def failed(exc: BaseException) -> Failed:
    """The job's failure: bad input says what was wrong (its message, never its class);
    anything else is internal, logged here (the worker's stderr) and reported plainly."""
    kind = failure_kind(exc)
    if kind is FailureKind.INTERNAL:
        traceback.print_exception(exc, file=sys.stderr)
        return Failed(kind, "an unexpected error in the planner; it was logged")
    text = " ".join(str(exc).split()) or "the planner refused the request"
    return Failed(kind, text[:MAX_DETAIL])


def exit_when_gone(server_pid: int) -> None:
    """Exit at once when the server is gone (killed with -9, say): no orphan keeps planning."""
    while True:
        time.sleep(0.2)
        try:
            os.kill(server_pid, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:
            pass


def serve(conn: Connection, task: Callable[..., None], server_pid: int, uploads_dir: str) -> None:
    """A worker's life: ``task(conn, *args)`` for every ``args`` received, until None or the
    server is gone. Hands uploaded (or removed) since the last task are rescanned first."""
    from robot_models.registry import add_spec_dir, refresh

    threading.Thread(target=exit_when_gone, args=(server_pid,), daemon=True).start()
    uploads = Path(uploads_dir)
    add_spec_dir(uploads)
    seen = _stamp(uploads)
    while True:
        try:
            args = conn.recv()
        except (EOFError, OSError):
            return
        if args is None:
            return
        if (now := _stamp(uploads)) != seen:
            refresh()
            seen = now
        task(conn, *args)


def _stamp(folder: Path) -> int | None:
    try:
        return folder.stat().st_mtime_ns
    except OSError:
        return None


def plan_worker(
    conn: Connection,
    plan_id: str,
    request_json: str,
    cache_dir: str,
    samples: int,
    resolution: float,
    server_pid: int | None = None,
    uploads_dir: str | None = None,
) -> None:
    """Plan the request (already checked by the route) and send Planned or Failed."""
    if server_pid is not None:
        threading.Thread(target=exit_when_gone, args=(server_pid,), daemon=True).start()
    reply: Planned | Failed
    try:
        from pydantic import ValidationError

        from robot_models.registry import add_spec_dir
        from robot_models.workspace import BuildParameters
        from schemas.plan import PlanRequest
        from service.mappers.commands import stored_hand_commands
        from service.planning import plan_grasp

        if uploads_dir is not None:
            add_spec_dir(Path(uploads_dir))
        try:
            req = PlanRequest.model_validate_json(request_json)
        except ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first["loc"]) or "(body)"
            raise InvalidRequestError(f"invalid request: {where}: {first['msg']}") from None
        params = BuildParameters(resolution=resolution, samples=samples)
        planned = plan_grasp(req, plan_id, Path(cache_dir), params)
        reply = Planned(planned.plan.model_dump_json(), stored_hand_commands(planned.hand_commands))
    except Exception as exc:  # reported to the job, never raised in the server
        reply = failed(exc)
    conn.send(reply)

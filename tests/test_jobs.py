"""Plan jobs: the kind of each failure crosses the worker boundary typed, is stored with the
job, and chooses the HTTP status; an older database file is migrated."""

from __future__ import annotations

import asyncio
import json
import multiprocessing as mp
import os
import sqlite3
import time
from pathlib import Path

import httpx
import pytest
from pydantic import ValidationError

from robot_models.errors import SpecError
from schemas.plan import PlanRequest
from service.errors import FAILURE_STATUS, FailureKind, InvalidRequestError, failure_kind
from service.examples import examples_dir
from service.jobs import JobRunner
from service.settings import Settings
from service.store import Store
from service.worker import Failed, Planned, plan_worker
from solvers.errors import SubproblemError
from tests.server import Server


def body(name: str) -> dict:
    return json.loads((examples_dir() / f"{name}.json").read_text())


def test_every_kind_has_its_status() -> None:
    """invalid request 422, deadline 504, internal 500, a dead worker 500."""
    assert FAILURE_STATUS == {
        FailureKind.INVALID_REQUEST: 422,
        FailureKind.DEADLINE: 504,
        FailureKind.INTERNAL: 500,
        FailureKind.WORKER_DIED: 500,
    }


def test_exceptions_are_classified_by_type() -> None:
    """Model and solver errors are the request's fault; anything else is internal, a
    ValidationError too (the request was parsed already: a result did not fit the wire)."""
    try:
        PlanRequest.model_validate({})
    except ValidationError as exc:
        wire = exc
    for e in (SpecError("x"), SubproblemError("x"), InvalidRequestError("x")):
        assert failure_kind(e) is FailureKind.INVALID_REQUEST
    for e in (RuntimeError("deadline"), KeyError("x"), wire):
        assert failure_kind(e) is FailureKind.INTERNAL  # the word "deadline" means nothing


def _run_worker(request_json: str) -> Planned | Failed:
    parent, child = mp.Pipe(duplex=False)
    plan_worker(child, "id", request_json, "/nonexistent", 2**8, 0.00635)
    reply = parent.recv()
    parent.close()
    return reply


def test_the_worker_sends_invalid_request_for_bad_input() -> None:
    doc = body("fig5_index_isotropic")
    doc["fingers"] = ["pinky"]  # past the route's check (called directly)
    reply = _run_worker(json.dumps(doc))
    assert isinstance(reply, Failed) and reply.kind is FailureKind.INVALID_REQUEST
    assert "pinky" in reply.detail
    reply = _run_worker("{not json")
    assert isinstance(reply, Failed) and reply.kind is FailureKind.INVALID_REQUEST
    assert reply.detail.startswith("invalid request: (body): Invalid JSON")


def test_the_worker_sends_internal_for_an_unexpected_error(monkeypatch) -> None:
    import service.planning

    def boom(*args, **kwargs):
        raise RuntimeError("the deadline of something else")

    monkeypatch.setattr(service.planning, "plan_grasp", boom)
    reply = _run_worker(json.dumps(body("fig4_two_sites")))
    # Its words stay in the worker's log: the job says only that it was unexpected.
    assert reply == Failed(
        FailureKind.INTERNAL, "an unexpected error in the planner; it was logged"
    )


# Worker stand-ins for the runner (module level: the forkserver imports them by name).
def sleeps(conn, *args) -> None:
    time.sleep(60)


def dies(conn, *args) -> None:
    os._exit(3)


def refuses(conn, *args) -> None:
    conn.send(Failed(FailureKind.INVALID_REQUEST, "SpecError: no"))


def plans(conn, *args) -> None:
    conn.send(Planned('{"id": "x"}', "null"))


@pytest.mark.parametrize(
    "worker,state,kind",
    [
        (sleeps, "failed", FailureKind.DEADLINE),
        (dies, "failed", FailureKind.WORKER_DIED),
        (refuses, "failed", FailureKind.INVALID_REQUEST),
        (plans, "done", None),
    ],
)
def test_the_runner_stores_each_outcome_with_its_kind(tmp_path, worker, state, kind) -> None:
    store = Store(tmp_path / "db.sqlite3")
    settings = Settings(database=tmp_path / "db.sqlite3", cache_dir=tmp_path, deadline_grace_s=0)

    async def go() -> None:
        runner = JobRunner(store, settings, worker=worker)
        store.create("job", "{}")
        # Only the sleeper must meet its deadline; the others may take a while to start on
        # a loaded machine (the fork server imports this module for them).
        await runner.submit("job", "{}", deadline_s=1.0 if worker is sleeps else 60.0)

    asyncio.run(go())
    row = store.get("job")
    assert row is not None and row.state == state and row.failure is kind
    if state == "done":
        assert row.plan == '{"id": "x"}' and row.commands == "null"


def test_the_route_maps_the_stored_kind_to_the_status(tmp_path, workspace_cache) -> None:
    """GET of a failed plan answers the status of its kind; a cancelled one 410 (a loopback
    server on a database holding one failed job of each kind)."""
    db = tmp_path / "db.sqlite3"
    store = Store(db)
    for kind in FailureKind:
        store.create(kind.value, "{}")
        store.set_failed(kind.value, kind, f"failed: {kind.value}")
    store.create("cancelled", "{}")
    store.set_state("cancelled", "cancelled", detail="cancelled")
    store.close()
    cache, params = workspace_cache
    server = Server(db, cache, params.samples).start()
    try:
        for kind in FailureKind:
            r = httpx.get(f"{server.url}/v1/plans/{kind.value}")
            assert r.status_code == FAILURE_STATUS[kind]
            assert r.json()["detail"] == f"failed: {kind.value}"
        assert httpx.get(f"{server.url}/v1/plans/cancelled").status_code == 410
    finally:
        server.stop()


OLD_SCHEMA = """CREATE TABLE jobs (id TEXT PRIMARY KEY, state TEXT NOT NULL, request TEXT NOT
NULL, plan TEXT, detail TEXT, created REAL NOT NULL, updated REAL NOT NULL)"""


def test_an_older_database_file_is_migrated(tmp_path: Path) -> None:
    """The columns are added; a failed job's kind comes from its stored reason; a done plan
    keeps its JSON and has no packets yet."""
    db = tmp_path / "old.sqlite3"
    con = sqlite3.connect(db)
    con.execute(OLD_SCHEMA)
    rows = {
        "late": ("failed", None, "the plan ran past its deadline and was stopped"),
        "died": ("failed", None, "the worker died (exit code -9)"),
        "stopped": ("failed", None, "the server stopped during the job"),
        "error": ("failed", None, "SpecError: hand 'utah_mit' has no finger 'pinky'"),
        "gone": ("cancelled", None, "cancelled"),
        "done": ("done", '{"id": "done"}', None),
    }
    for k, (state, plan, detail) in rows.items():
        con.execute("INSERT INTO jobs VALUES (?, ?, '{}', ?, ?, 0, 0)", (k, state, plan, detail))
    con.commit()
    con.close()
    store = Store(db)
    kinds = {k: store.get(k).failure for k in rows}  # type: ignore[union-attr]
    assert kinds == {
        "late": FailureKind.DEADLINE,
        "died": FailureKind.WORKER_DIED,
        "stopped": FailureKind.WORKER_DIED,
        "error": FailureKind.INTERNAL,
        "gone": None,
        "done": None,
    }
    done = store.get("done")
    assert done is not None and done.plan == '{"id": "done"}' and done.commands is None
    store.set_commands("done", "null")
    assert store.get("done").commands == "null"  # type: ignore[union-attr]
    store.close()
    Store(db).close()  # opening a migrated file again changes nothing

"""The planning worker: one process per plan, so a deadline or a cancel can stop it hard."""

from __future__ import annotations

import os
import threading
import time
import traceback
from multiprocessing.connection import Connection
from pathlib import Path


def _watch(server_pid: int) -> None:
    """Exit at once when the server is gone (killed with -9, say): no orphan keeps planning."""
    while True:
        time.sleep(0.2)
        try:
            os.kill(server_pid, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:
            pass


def plan_worker(
    conn: Connection,
    request_json: str,
    cache_dir: str,
    samples: int,
    resolution: float,
    server_pid: int | None = None,
    uploads_dir: str | None = None,
) -> None:
    """Run one plan; send ("ok", plan JSON) or ("error", one-line reason) and exit."""
    if server_pid is not None:
        threading.Thread(target=_watch, args=(server_pid,), daemon=True).start()
    try:
        from robot_models.registry import add_spec_dir
        from robot_models.workspace import BuildParameters

        if uploads_dir is not None:
            add_spec_dir(Path(uploads_dir))
        from schemas.plan import PlanRequest
        from service.convert import run_plan

        req = PlanRequest.model_validate_json(request_json)
        params = BuildParameters(resolution=resolution, samples=samples)
        plan = run_plan(req, Path(cache_dir), params)
        conn.send(("ok", plan.model_dump_json()))
    except Exception as exc:  # reported to the job, never raised in the server
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        conn.send(("error", last))
    finally:
        conn.close()

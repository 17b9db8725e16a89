"""Running plans off the event loop: at most ``workers`` plans at once, each in one of the
long-lived worker processes of ``service.plan_pool`` (warm: models loaded once per worker),
whose worker is killed and replaced when the plan's deadline (plus a grace) has passed or
its job is cancelled. Outcomes go to the store.

A job first waits for its hand's workspace models (``service.workspaces``): a build is
never charged to a plan's deadline, whose clock starts when the task is sent to a worker. At most
``workers + max_queued`` jobs are admitted at once; beyond that ``admit`` raises
``QueueFullError`` with the seconds after which to retry.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import multiprocessing as mp
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from service.errors import FailureKind
from service.plan_pool import WorkerPool
from service.settings import Settings, uploads_folder
from service.store import Store, StoreUnavailableError
from service.worker import Failed, Planned, plan_worker
from service.workspaces import BuildFailedError, Workspaces

log = logging.getLogger(__name__)


class QueueFullError(Exception):
    """No room for another job now; retry after ``retry_after_s`` [s]."""

    def __init__(self, admitted: int, retry_after_s: int) -> None:
        super().__init__(f"{admitted} plans are queued or running; retry in {retry_after_s} s")
        self.admitted, self.retry_after_s = admitted, retry_after_s


def _nothing() -> None:
    """The fork server's first child (module-level: it imports it by name)."""


@dataclass
class JobRunner:
    store: Store
    settings: Settings
    worker: Callable[..., None] = plan_worker  # module-level (the forkserver imports it)
    _tasks: dict[str, asyncio.Task[None]] = field(default_factory=dict)
    _durations: deque[float] = field(default_factory=lambda: deque(maxlen=32))

    def __post_init__(self) -> None:
        self._ctx = mp.get_context("forkserver")
        # The library imports osqp and cvxpy lazily (solvers/programs/lazy.py): preloaded,
        # no worker imports them mid-plan (cvxpy, the task error's fallback, takes 0.4 s).
        self._ctx.set_forkserver_preload(["service.worker", "service.planning", "osqp", "cvxpy"])
        self.workspaces = Workspaces(self.settings, self._ctx)
        self._pool = WorkerPool(
            self._ctx,
            self.worker,
            os.getpid(),
            str(uploads_folder(self.settings)),
            self.settings.workers,
        )

    async def start(self) -> None:
        """Start the fork server and let it preload the planner (seconds), off the loop: a
        first plan would otherwise wait for it on the loop, stalling every request."""

        def first() -> None:
            p = self._ctx.Process(target=_nothing)
            p.start()
            p.join()

        await asyncio.to_thread(first)
        await self._pool.warm()

    def task(self, job_id: str) -> asyncio.Task[None] | None:
        """The job's task while it is queued or running."""
        t = self._tasks.get(job_id)
        return t if t is not None and not t.done() else None

    def admit(self) -> None:
        """Raise QueueFullError when ``workers + max_queued`` jobs are queued or running."""
        s = self.settings
        admitted = sum(not t.done() for t in self._tasks.values())
        if admitted < s.workers + s.max_queued:
            return
        mean = sum(self._durations) / len(self._durations) if self._durations else 1.0
        waves = (admitted - s.workers + 1) / s.workers
        raise QueueFullError(admitted, min(600, max(1, math.ceil(mean * waves))))

    def submit(
        self,
        job_id: str,
        request_json: str,
        deadline_s: float,
        hand: str | None = None,
        fingers: Sequence[str] = (),
    ) -> asyncio.Task[None]:
        task = asyncio.create_task(self._run(job_id, request_json, deadline_s, hand, fingers))
        self._tasks[job_id] = task
        task.add_done_callback(lambda t: self._forget(job_id, t))
        return task

    def _forget(self, job_id: str, task: asyncio.Task[None]) -> None:
        if self._tasks.get(job_id) is task:
            del self._tasks[job_id]
        if not task.cancelled() and (exc := task.exception()) is not None:
            log.error("job %s: %s: %s", job_id, type(exc).__name__, exc)

    async def wait(self, task: asyncio.Task[None]) -> None:
        """Until the job ends (a client that stops waiting does not cancel it); raises what
        the job raised (a broken store), not its cancellation."""
        await asyncio.wait({task})
        if not task.cancelled() and (exc := task.exception()) is not None:
            raise exc

    async def _run(
        self,
        job_id: str,
        request_json: str,
        deadline_s: float,
        hand: str | None,
        fingers: Sequence[str],
    ) -> None:
        if hand is not None:
            try:
                await self.workspaces.ensure(hand, fingers)
            except BuildFailedError as exc:
                self.store.set_failed(job_id, exc.kind, exc.detail)
                return
        async with self._pool.worker() as w:
            row = self.store.get(job_id)
            if row is None or row.state == "cancelled":
                w.healthy = True  # it was given nothing
                return
            self.store.set_state(job_id, "running")
            s = self.settings
            w.conn.send(
                (
                    job_id,
                    request_json,
                    str(s.cache_dir),
                    s.workspace_samples,
                    s.workspace_resolution,
                )
            )
            start = time.monotonic()
            limit = start + deadline_s + s.deadline_grace_s
            try:
                while not await w.readable(min(0.25, limit - time.monotonic())):
                    if not w.process.is_alive():
                        self.store.set_failed(
                            job_id,
                            FailureKind.WORKER_DIED,
                            f"the worker died (exit code {w.process.exitcode})",
                        )
                        return
                    if time.monotonic() > limit:
                        self.store.set_failed(
                            job_id,
                            FailureKind.DEADLINE,
                            "the plan ran past its deadline and was stopped",
                        )
                        return
                reply = w.conn.recv()
                w.healthy = True
                self._durations.append(time.monotonic() - start)
                if isinstance(reply, Planned):
                    self.store.set_done(job_id, reply.plan, reply.commands)
                elif isinstance(reply, Failed):
                    self.store.set_failed(job_id, reply.kind, reply.detail)
                else:
                    self.store.set_failed(
                        job_id, FailureKind.INTERNAL, f"the worker answered {type(reply).__name__}"
                    )
            except (EOFError, OSError):
                code = w.process.exitcode
                self.store.set_failed(
                    job_id, FailureKind.WORKER_DIED, f"the worker died (exit code {code})"
                )
            except asyncio.CancelledError:
                self.store.set_state(job_id, "cancelled", detail="cancelled")
                raise

    def cancel(self, job_id: str) -> bool:
        """Stop a queued or running job; True when there was one."""
        task = self.task(job_id)
        if task is None:
            return False
        task.cancel()
        self.store.set_state(job_id, "cancelled", detail="cancelled")
        return True

    async def shutdown(self) -> None:
        tasks = list(self._tasks.values())
        for job_id in list(self._tasks):
            with contextlib.suppress(StoreUnavailableError):
                self.cancel(job_id)
        for t in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        await self.workspaces.shutdown()
        await self._pool.shutdown()

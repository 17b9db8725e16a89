"""Running plans off the event loop: at most ``workers`` plan processes at once (forked from
a forkserver that preloads the planner), each killed when its deadline (plus a grace) has
passed or when its job is cancelled. Outcomes go to the store."""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from service.errors import FailureKind
from service.settings import Settings, uploads_folder
from service.store import Store
from service.worker import Failed, Planned, plan_worker


@dataclass
class JobRunner:
    store: Store
    settings: Settings
    worker: Callable[..., None] = plan_worker  # module-level (the forkserver imports it)
    _sem: asyncio.Semaphore = field(init=False)
    _procs: dict[str, mp.process.BaseProcess] = field(default_factory=dict)
    _tasks: dict[str, asyncio.Task[None]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._sem = asyncio.Semaphore(self.settings.workers)
        self._ctx = mp.get_context("forkserver")
        self._ctx.set_forkserver_preload(["service.worker", "service.planning"])

    def running(self, job_id: str) -> bool:
        t = self._tasks.get(job_id)
        return t is not None and not t.done()

    def submit(self, job_id: str, request_json: str, deadline_s: float) -> asyncio.Task[None]:
        task = asyncio.create_task(self._run(job_id, request_json, deadline_s))
        self._tasks[job_id] = task
        return task

    async def _run(self, job_id: str, request_json: str, deadline_s: float) -> None:
        async with self._sem:
            row = self.store.get(job_id)
            if row is None or row.state == "cancelled":
                return
            self.store.set_state(job_id, "running")
            parent, child = self._ctx.Pipe(duplex=False)
            s = self.settings
            proc = self._ctx.Process(
                target=self.worker,
                args=(
                    child,
                    job_id,
                    request_json,
                    str(s.cache_dir),
                    s.workspace_samples,
                    s.workspace_resolution,
                    os.getpid(),
                    str(uploads_folder(s)),
                ),
                daemon=True,
            )
            proc.start()
            child.close()
            self._procs[job_id] = proc
            limit = time.monotonic() + deadline_s + self.settings.deadline_grace_s
            try:
                while not parent.poll():
                    if not proc.is_alive() and not parent.poll():
                        self.store.set_failed(
                            job_id,
                            FailureKind.WORKER_DIED,
                            f"the worker died (exit code {proc.exitcode})",
                        )
                        return
                    if time.monotonic() > limit:
                        proc.kill()
                        self.store.set_failed(
                            job_id,
                            FailureKind.DEADLINE,
                            "the plan ran past its deadline and was stopped",
                        )
                        return
                    await asyncio.sleep(0.01)
                reply = parent.recv()
                if isinstance(reply, Planned):
                    self.store.set_done(job_id, reply.plan, reply.commands)
                elif isinstance(reply, Failed):
                    self.store.set_failed(job_id, reply.kind, reply.detail)
                else:
                    self.store.set_failed(
                        job_id, FailureKind.INTERNAL, f"the worker answered {type(reply).__name__}"
                    )
            except (EOFError, OSError):
                self.store.set_failed(job_id, FailureKind.WORKER_DIED, "the worker died")
            except asyncio.CancelledError:
                proc.kill()
                self.store.set_state(job_id, "cancelled", detail="cancelled")
                raise
            finally:
                parent.close()
                proc.join(timeout=1)
                self._procs.pop(job_id, None)

    def cancel(self, job_id: str) -> bool:
        """Stop a queued or running job; True when there was one."""
        task = self._tasks.get(job_id)
        if task is None or task.done():
            return False
        task.cancel()
        self.store.set_state(job_id, "cancelled", detail="cancelled")
        return True

    async def shutdown(self) -> None:
        for job_id in list(self._tasks):
            self.cancel(job_id)
        for t in list(self._tasks.values()):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t

"""The server's plan worker processes: at most ``size`` long-lived workers
(``service.worker.serve``), forked from the fork server that preloads the planner. A job
takes an idle worker, sends it one task and waits for the answer on its pipe (woken by the
event loop when the pipe is readable, no polling delay); a worker past its deadline,
cancelled, dead or in doubt is killed, and a fresh one is started in its place off the
event loop, so the pool stays warm.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing as mp
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess

from service.worker import serve
from service.worker_task import readable


@dataclass(eq=False)
class Worker:
    process: BaseProcess
    conn: Connection
    healthy: bool = False  # set once its answer was read whole: it may take another task

    async def readable(self, timeout: float) -> bool:
        """Whether the pipe has something to read (an answer, or EOF: the worker died),
        waiting at most ``timeout`` [s] without blocking the event loop."""
        if self.conn.poll():
            return True
        await readable([self.conn.fileno()], timeout)
        return self.conn.poll()


class WorkerPool:
    def __init__(
        self,
        ctx: mp.context.ForkServerContext,
        task: Callable[..., None],
        server_pid: int,
        uploads_dir: str,
        size: int,
    ) -> None:
        self._ctx, self._task, self._size = ctx, task, size
        self._args = (server_pid, uploads_dir)
        self._idle: list[Worker] = []
        self._slots = asyncio.Semaphore(size)
        self._starting: set[asyncio.Task[None]] = set()
        self._all: set[Worker] = set()

    def _spawn(self) -> Worker:
        """A new worker (blocking: a round trip to the fork server)."""
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(target=serve, args=(child, self._task, *self._args), daemon=True)
        proc.start()
        child.close()
        w = Worker(proc, parent)
        self._all.add(w)
        return w

    async def _add_idle(self) -> None:
        w = await asyncio.to_thread(self._spawn)
        self._idle.append(w)

    async def warm(self) -> None:
        """Start the workers now (each its first task would otherwise pay for it)."""
        await asyncio.gather(*(self._add_idle() for _ in range(self._size - len(self._idle))))

    @contextlib.asynccontextmanager
    async def worker(self) -> AsyncIterator[Worker]:
        """An idle worker for one task; after it, the worker goes back to the idle ones if
        it is ``healthy``, else it is killed and replaced in the background."""
        async with self._slots:
            w = None
            while self._idle and w is None:
                cand = self._idle.pop()
                if cand.process.is_alive():
                    w = cand
                else:
                    await self._discard(cand)
            if w is None:
                w = await asyncio.to_thread(self._spawn)
            w.healthy = False
            try:
                yield w
            finally:
                if w.healthy:
                    self._idle.append(w)
                else:
                    await self._discard(w)
                    t = asyncio.get_running_loop().create_task(self._add_idle())
                    self._starting.add(t)
                    t.add_done_callback(self._starting.discard)

    async def _discard(self, w: Worker) -> None:
        self._all.discard(w)
        w.process.kill()
        w.conn.close()
        await asyncio.to_thread(w.process.join, 1)

    async def shutdown(self) -> None:
        for t in list(self._starting):
            t.cancel()
        for t in list(self._starting):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        for w in list(self._all):
            await self._discard(w)
        self._idle.clear()

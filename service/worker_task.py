"""One task in a worker process of its own, awaited off the event loop.

``run_in_worker`` starts ``target(conn, *args)`` in a fresh process (the child end of a
fresh one-way pipe first, as every worker function of the service takes it) and returns the
one message the worker sends. The wait is event-driven, like ``service.plan_pool``'s: the
event loop wakes when the pipe is readable (a reply, or EOF) or the process's sentinel is
(it ended), never by polling on a timer. A worker that ends without replying is the
caller's error (``on_death(exitcode)``), one that runs past ``timeout_s`` is killed and is
the caller's error too (``on_timeout()``). In the end, also when the awaiting task is
cancelled, the process is killed if it still runs and is joined in a thread: the event loop
never blocks on it.
"""

from __future__ import annotations

import asyncio
import multiprocessing as mp
from collections.abc import Callable
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

Context = mp.context.ForkServerContext | mp.context.SpawnContext | mp.context.ForkContext

EXIT_WAIT_S = 1.0  # [s] how long an EOF waits for the process's exit code
JOIN_S = 5.0  # [s] the most a killed process is waited for (in a thread)


async def run_in_worker(
    ctx: Context,
    target: Callable[..., None],
    args: tuple[Any, ...],
    *,
    timeout_s: float,
    on_death: Callable[[int | None], BaseException],
    on_timeout: Callable[[], BaseException],
) -> Any:
    """The message ``target(conn, *args)`` sends on ``conn`` from its own process of
    ``ctx``, received within ``timeout_s`` [s] of the start; ``on_death(exitcode)`` raised
    when the process ends (or closes its end) without a reply, ``on_timeout()`` when the
    time runs out (the process killed). The start runs in a thread (the first one may launch
    the fork server)."""
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=target, args=(child, *args), daemon=True)
    start = asyncio.ensure_future(asyncio.to_thread(proc.start))
    try:
        await asyncio.shield(start)  # cancelled meanwhile: the finally waits for the start
        child.close()  # the worker holds its end: EOF once it exits
        return await _reply(parent, proc, timeout_s, on_death, on_timeout)
    finally:
        parent.close()
        await _stop(proc, start, child)


async def _reply(
    parent: Connection,
    proc: BaseProcess,
    timeout_s: float,
    on_death: Callable[[int | None], BaseException],
    on_timeout: Callable[[], BaseException],
) -> Any:
    loop = asyncio.get_running_loop()
    stop = loop.time() + timeout_s
    while True:
        if parent.poll():  # a reply (read whole), or EOF: it closed its end or died
            try:
                return parent.recv()
            except (EOFError, OSError):
                # Its pipe closes as it exits, a moment before the exit can be reaped: join
                # it (in a thread: the loop runs on) so the exit code is known.
                await asyncio.to_thread(proc.join, EXIT_WAIT_S)
                raise on_death(proc.exitcode) from None
        if not proc.is_alive():
            if parent.poll():  # it replied, then ended: the reply counts
                continue
            raise on_death(proc.exitcode)
        left = stop - loop.time()
        if left <= 0:
            proc.kill()
            raise on_timeout()
        await readable([parent.fileno(), proc.sentinel], left)


async def readable(fds: list[int], timeout: float) -> None:
    """Return once one of ``fds`` is readable, or after ``timeout`` [s], without blocking
    the event loop (``loop.add_reader``: no polling)."""
    loop = asyncio.get_running_loop()
    ready: asyncio.Future[None] = loop.create_future()

    def wake() -> None:
        if not ready.done():
            ready.set_result(None)

    for fd in fds:
        loop.add_reader(fd, wake)
    try:
        await asyncio.wait_for(ready, max(timeout, 0.0))
    except TimeoutError:
        pass
    finally:
        for fd in fds:
            loop.remove_reader(fd)


async def _stop(proc: BaseProcess, start: asyncio.Future[None], child: Connection) -> None:
    """Kill the process if it runs and join it in a thread. A start still going on (the
    caller was cancelled meanwhile) is waited for, and the process killed once it has
    started even if this wait is cancelled too: no worker runs on unwatched."""

    def stop(_: object = None) -> None:
        child.close()  # only once started: the start hands the worker this end
        if proc.pid is not None and proc.is_alive():
            proc.kill()

    if not start.done():
        start.add_done_callback(stop)
        await asyncio.wait([start])
    stop()
    if proc.pid is not None:
        await asyncio.to_thread(proc.join, JOIN_S)

"""Model work a request waits for (a plan's figure, its command packets) in a small pool of
processes. matplotlib and Pinocchio hold the GIL for long stretches: in a thread of the
server's process they stalled its event loop (a /healthz waited 0.4 s behind a figure).
Each process keeps its own loaded models, so no lock is shared; a pool whose process died
is replaced.
"""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import os
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, TypeVar

from service.problems import ProblemError

R = TypeVar("R")


def _start(uploads_dir: str, server_pid: int) -> None:
    """A pool process's start: the uploads' specs registered, and the same orphan guard as a
    plan worker's. Without it a server killed with -9 left its model processes, and with
    them the fork server they keep alive, running for good."""
    import threading

    from robot_models.registry import add_spec_dir
    from service.worker import exit_when_gone

    threading.Thread(target=exit_when_gone, args=(server_pid,), daemon=True).start()
    add_spec_dir(Path(uploads_dir))


class ModelProcessError(RuntimeError):
    """An error in a pool process, as it crosses back (some exceptions do not unpickle):
    ``str`` names its class for the log; ``message`` is its own text, for a client."""

    @property
    def message(self) -> str:
        return str(self.args[1]) if len(self.args) > 1 else str(self)


def _call(fn: Callable[..., R], args: tuple[Any, ...]) -> R:
    """``fn(*args)`` in a pool process, with the registry rescanned (uploads since). An
    error crosses back as a ModelProcessError, which the server answers as an internal
    error: routes check their inputs before this."""
    from robot_models.registry import refresh

    refresh()
    try:
        return fn(*args)
    except Exception as exc:
        raise ModelProcessError(f"{type(exc).__name__}: {exc}", str(exc)) from None


class ModelPool:
    def __init__(self, processes: int, uploads_dir: Path) -> None:
        self._processes, self._uploads = processes, str(uploads_dir)
        self._pool = self._new()

    def _new(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            self._processes,
            mp_context=mp.get_context("forkserver"),
            initializer=_start,
            initargs=(self._uploads, os.getpid()),
        )

    async def run(self, fn: Callable[..., R], *args: Any) -> R:
        """``fn(*args)`` (module-level, picklable arguments) in a pool process; a 503
        problem when the process died (the pool is replaced for the next request)."""
        pool = self._pool
        try:
            # Submitted from a thread: a submit may start a process (a fork server round trip).
            future = await asyncio.to_thread(pool.submit, _call, fn, args)
            return await asyncio.wrap_future(future)
        except BrokenProcessPool:
            if self._pool is pool:
                pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new()
            raise ProblemError(
                503, "Model process died", "the process drawing or computing it died; retry"
            ) from None

    def shutdown(self, timeout_s: float = 10.0) -> None:
        """Stop the pool: waiting queued work cancelled, then its processes joined, so that
        its queues' semaphores are released (with ``wait=False`` a stopped server logged "5
        leaked semaphore objects"). A process still busy after ``timeout_s`` is killed."""
        pool = self._pool
        joined = threading.Thread(
            target=pool.shutdown, kwargs={"wait": True, "cancel_futures": True}, daemon=True
        )
        joined.start()
        joined.join(timeout_s)
        if joined.is_alive():
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                process.kill()
            joined.join(timeout_s)

"""The local engine: one worker process per core, each a ``PlanRunner`` that keeps its
models warm between tasks. A worker gets one task at a time over a pipe; one past its
deadline is killed (SIGKILL) and replaced, the task recorded as failed, and so is a worker
that dies. Results stream back in the order they finish.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Generator, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess

from service.batch.inputs import Task
from service.batch.runner import Outcome, PlanRunner, RunnerConfig
from service.errors import FailureKind

READY = "ready"
START_TIMEOUT_S = 300.0  # a worker that cannot import and start in this long is broken


def _worker(conn: Connection, config: RunnerConfig, parent_pid: int, name: str) -> None:
    """A worker's life: warm up, say ready, then plan (plan_id, request_json) until told to
    stop (None) or the parent is gone."""
    from service.worker import exit_when_gone  # exits at once when the batch process is killed

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the batch process's to handle
    threading.Thread(target=exit_when_gone, args=(parent_pid,), daemon=True).start()
    runner = PlanRunner(config, name)
    conn.send(READY)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        plan_id, request_json = msg
        conn.send(runner.run(plan_id, request_json))


@dataclass(eq=False)
class _Slot:
    name: str
    process: BaseProcess
    conn: Connection
    ready: bool = False
    task: Task | None = None
    started: float = 0.0  # [s] monotonic, when the task was sent (or the process started)
    done: int = 0


class LocalEngine:
    """``workers`` processes (default: every core); ``deadline`` (task -> seconds) is the hard
    limit on one task's wall time in its worker."""

    name = "local"

    def __init__(self, config: RunnerConfig, workers: int | None = None) -> None:
        self.config = config
        self.workers = max(1, workers or os.cpu_count() or 1)
        # A fork server imports the planner once; each worker (and each replacement of a
        # worker killed at its deadline) is forked from it, warm and at once.
        self._ctx = mp.get_context("forkserver")
        self._ctx.set_forkserver_preload(list(config.modules))
        self._count = 0

    def _start(self) -> _Slot:
        self._count += 1
        name = f"local-{self._count}"
        parent, child = self._ctx.Pipe()
        p = self._ctx.Process(
            target=_worker, args=(child, self.config, os.getpid(), name), name=name, daemon=True
        )
        p.start()
        child.close()
        return _Slot(name, p, parent, started=time.monotonic())

    @staticmethod
    def _stop(slot: _Slot, hard: bool) -> None:
        if hard:
            slot.process.kill()
        else:
            try:
                slot.conn.send(None)
            except OSError:
                slot.process.kill()
        slot.process.join(5.0)
        if slot.process.is_alive():
            slot.process.kill()
            slot.process.join()
        slot.conn.close()

    def run(
        self, tasks: Iterable[Task], deadline_of: Callable[[Task], float]
    ) -> Generator[Outcome, None, None]:
        """Each task's Outcome, as it finishes; the input is read only as workers free up."""
        pending = iter(tasks)
        slots = [self._start() for _ in range(self.workers)]
        exhausted = False
        try:
            while True:
                for k, slot in enumerate(slots):
                    if slot.ready and slot.task is None and not exhausted:
                        task = next(pending, None)
                        if task is None:
                            exhausted = True
                            break
                        slot.task, slot.started = task, time.monotonic()
                        try:
                            slot.conn.send((task.plan_id, task.request_json))
                        except OSError:  # it died while idle: the task is recorded failed
                            died = "the worker died while idle"
                            yield from self._replace(slots, k, FailureKind.WORKER_DIED, died)
                busy = [s for s in slots if s.task is not None or not s.ready]
                if exhausted and not any(s.task is not None for s in slots):
                    return
                yield from self._collect(slots, busy, deadline_of)
        finally:
            for slot in slots:
                self._stop(slot, hard=slot.task is not None)

    def _limit(self, slot: _Slot, deadline_of: Callable[[Task], float]) -> float:
        if slot.task is None:
            return slot.started + START_TIMEOUT_S
        return slot.started + deadline_of(slot.task)

    def _collect(
        self, slots: list[_Slot], busy: list[_Slot], deadline_of: Callable[[Task], float]
    ) -> Iterator[Outcome]:
        """Wait for the first reply or deadline among the busy workers; yield what ended."""
        now = time.monotonic()
        first = min(self._limit(s, deadline_of) for s in busy)
        ready = wait([s.conn for s in busy], timeout=max(0.0, first - now))
        now = time.monotonic()
        for k, slot in enumerate(slots):
            if slot not in busy:
                continue
            if slot.conn in ready:
                try:
                    msg = slot.conn.recv()
                except (EOFError, OSError):
                    yield from self._replace(slots, k, FailureKind.WORKER_DIED, "the worker died")
                    continue
                if msg == READY:
                    slot.ready = True
                    continue
                slot.task, slot.done = None, slot.done + 1
                yield msg
            elif now >= self._limit(slot, deadline_of):
                if slot.task is None:
                    raise RuntimeError(f"the worker {slot.name} did not start")
                limit = deadline_of(slot.task)
                detail = f"stopped past the batch deadline of {limit:g} s"
                yield from self._replace(slots, k, FailureKind.DEADLINE, detail)

    def _replace(
        self, slots: list[_Slot], k: int, kind: FailureKind, detail: str
    ) -> Iterator[Outcome]:
        slot = slots[k]
        task, seconds = slot.task, time.monotonic() - slot.started
        self._stop(slot, hard=True)
        slots[k] = self._start()
        if task is None:
            raise RuntimeError(f"the worker {slot.name} died before it started")
        yield Outcome(task.plan_id, None, kind, detail, seconds, slot.name)

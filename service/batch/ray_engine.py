"""The Ray engine (``--ray local`` / ``--ray auto`` / ``--ray ADDRESS``): one actor per
worker, each holding a ``PlanRunner`` whose models load once and stay warm. Submission is
bounded (one task in flight per actor; the input is read only as actors free up), results
stream back as they finish (``ray.wait``), and a task past its deadline has its actor
killed and replaced, the task recorded as failed, as does an actor that dies.

What travels per task: the plan id and the request's JSON (about 1 kB) there, the plan's
JSON back. What each actor keeps: hands, arms and workspace models (loaded from its node's
cache folder, built there if missing).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Iterable, Iterator
from typing import Any

from service.batch.inputs import Task
from service.batch.runner import Outcome, PlanRunner, RunnerConfig
from service.errors import FailureKind

START_TIMEOUT_S = 300.0  # an actor that cannot import and load in this long is broken
Actor = tuple[str, Any]  # name, actor handle


class RayUnavailableError(Exception):
    """The ``ray`` package is not installed, or the cluster cannot be reached."""


class _Actor:
    """The actor's body (wrapped by ``ray.remote`` when the engine starts)."""

    def __init__(self, config: RunnerConfig, name: str) -> None:
        self.runner = PlanRunner(config, name)

    def ready(self) -> str:
        return self.runner.worker

    def run(self, plan_id: str, request_json: str) -> Outcome:
        return self.runner.run(plan_id, request_json)


class RayEngine:
    """``address``: ``"local"`` starts a private Ray on this machine with ``workers`` CPUs;
    ``"auto"`` joins the running cluster; anything else is a cluster address."""

    name = "ray"

    def __init__(self, config: RunnerConfig, address: str, workers: int | None = None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise RayUnavailableError(
                "the Ray engine needs the ray package: pip install 'grasp-society[ray]'"
            ) from exc
        self._ray = ray
        self.config = config
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            try:
                if address == "local":
                    ray.init(address="local", num_cpus=workers, **kwargs)  # never another's
                else:
                    ray.init(address=address, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise RayUnavailableError(
                    f"cannot start or join Ray at {address!r}: {exc}"
                ) from exc
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = max(1, workers or cpus)
        self._remote: Any = ray.remote(num_cpus=1, max_restarts=0)(_Actor)
        self._count = 0
        self._starting: dict[Any, tuple[Actor, float]] = {}  # ready ref -> actor, t0
        self._idle: list[Actor] = []
        self._flight: dict[Any, tuple[Actor, Task, float]] = {}  # run ref -> actor, task, t0

    def _start(self) -> None:
        self._count += 1
        name = f"ray-{self._count}"
        handle: Any = self._remote.remote(self.config, name)
        self._starting[handle.ready.remote()] = ((name, handle), time.monotonic())

    def _replace(self, actor: Actor) -> None:
        self._ray.kill(actor[1], no_restart=True)
        self._start()

    def run(
        self, tasks: Iterable[Task], deadline_of: Callable[[Task], float]
    ) -> Generator[Outcome, None, None]:
        """Each task's Outcome, as it finishes; the input is read only as actors free up."""
        ray = self._ray
        pending = iter(tasks)
        for _ in range(self.workers):
            self._start()
        exhausted = False
        try:
            while True:
                while self._idle and not exhausted:
                    task = next(pending, None)
                    if task is None:
                        exhausted = True
                        break
                    actor = self._idle.pop()
                    ref = actor[1].run.remote(task.plan_id, task.request_json)
                    self._flight[ref] = (actor, task, time.monotonic())
                if exhausted and not self._flight:
                    return
                limits = [t0 + deadline_of(task) for _, task, t0 in self._flight.values()]
                limits += [t0 + START_TIMEOUT_S for _, t0 in self._starting.values()]
                done, _ = ray.wait(
                    [*self._flight, *self._starting],
                    num_returns=1,
                    timeout=max(0.0, min(limits) - time.monotonic()),
                )
                for ref in done:
                    if ref in self._starting:
                        actor, _ = self._starting.pop(ref)
                        ray.get(ref)  # an actor that cannot start stops the run
                        self._idle.append(actor)
                    else:
                        yield self._finished(ref)
                yield from self._overdue(deadline_of)
        finally:
            actors = [a for a, _, _ in self._flight.values()]
            actors += [a for a, _ in self._starting.values()] + self._idle
            for actor in actors:
                ray.kill(actor[1], no_restart=True)
            self._flight.clear()
            self._starting.clear()
            self._idle.clear()

    def _finished(self, ref: Any) -> Outcome:
        ray = self._ray
        actor, task, t0 = self._flight.pop(ref)
        try:
            outcome: Outcome = ray.get(ref)
        except ray.exceptions.RayError as exc:  # the actor died
            self._replace(actor)
            detail = f"the worker died ({type(exc).__name__})"
            seconds = time.monotonic() - t0
            return Outcome(task.plan_id, None, FailureKind.WORKER_DIED, detail, seconds, actor[0])
        self._idle.append(actor)
        return outcome

    def _overdue(self, deadline_of: Callable[[Task], float]) -> Iterator[Outcome]:
        now = time.monotonic()
        for ref, (actor, task, t0) in list(self._flight.items()):
            if now >= t0 + deadline_of(task):
                del self._flight[ref]
                self._replace(actor)
                detail = f"stopped past the batch deadline of {deadline_of(task):g} s"
                yield Outcome(task.plan_id, None, FailureKind.DEADLINE, detail, now - t0, actor[0])
        for _, t0 in self._starting.values():
            if now > t0 + START_TIMEOUT_S:
                raise RayUnavailableError("a Ray worker did not start in time")

"""A batch run: read and check the input, skip what the output folder already holds, build
the workspace models it needs once, stream the rest through an engine and record every
outcome as it arrives."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Generator, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from schemas.plan import PlanRequest
from service.batch.inputs import BadLine, Task, read_tasks
from service.batch.output import BatchOutput
from service.batch.runner import Outcome, RunnerConfig

DEADLINE_GRACE_S = 5.0  # [s] past a request's own options.deadline_s, its worker is killed
SIMULATION_ALLOWANCE_S = 30.0  # [s] more with --simulate (a simulation's own time limit)


class BadInputError(Exception):
    """A malformed input line under ``strict`` (the message names the line)."""


class Engine(Protocol):
    name: str
    workers: int

    def run(
        self, tasks: Iterable[Task], deadline_of: Callable[[Task], float]
    ) -> Generator[Outcome, None, None]: ...


@dataclass
class Progress:
    """Where a run stands; ``todo`` counts this run's tasks (those not done before)."""

    todo: int
    planned: int = 0
    failed: int = 0
    started: float = field(default_factory=time.monotonic)

    @property
    def finished(self) -> int:
        return self.planned + self.failed


@dataclass(frozen=True)
class BatchReport:
    tasks: int  # distinct plan requests in the input
    already_done: int  # planned by an earlier run: skipped
    planned: int
    failed: int
    rejected: tuple[BadLine, ...]
    duplicates: int  # input requests identical to an earlier line's
    seconds: float


@dataclass
class _Scan:
    ids: set[str] = field(default_factory=set)
    bad: list[BadLine] = field(default_factory=list)
    duplicates: int = 0
    fingers: set[tuple[str, str]] = field(default_factory=set)


def scan(path: Path, strict: bool) -> _Scan:
    """Check every line first: under ``strict`` the first bad one stops the run before any
    plan; otherwise bad lines are collected (and skipped)."""
    s = _Scan()
    for item in read_tasks(path):
        if isinstance(item, BadLine):
            if strict:
                raise BadInputError(f"{path}:{item.line}: {item.message}")
            s.bad.append(item)
        elif item.plan_id in s.ids:
            s.duplicates += 1
        else:
            s.ids.add(item.plan_id)
            req = PlanRequest.model_validate_json(item.request_json)
            if req.hand is not None:
                s.fingers.update((req.hand, f) for f in req.fingers)
    return s


def prepare_models(
    fingers: Iterable[tuple[str, str]], config: RunnerConfig, say: Callable[[str], None]
) -> None:
    """Build the missing workspace models into the cache once, before any worker starts
    (workers then only load them: no plan's deadline pays for a build)."""
    from robot_models.registry import load_hand
    from robot_models.workspace import BuildParameters, load_or_build

    params = BuildParameters(resolution=config.resolution, samples=config.samples)
    for hand_name, finger in sorted(fingers):
        hand = load_hand(hand_name)
        if finger not in hand.finger_names:
            continue  # the plan will fail with the planner's own message
        t0 = time.perf_counter()
        model = load_or_build(hand, finger, config.cache_dir, params)
        if model.build_time_s and time.perf_counter() - t0 > 1.0:
            say(f"workspace model {hand_name}/{finger} built ({model.build_time_s:.1f} s)")


def run_batch(
    path: Path,
    out: Path,
    engine_of: Callable[[], Engine],
    config: RunnerConfig,
    *,
    strict: bool = False,
    deadline_s: float | None = None,
    progress: Callable[[Progress], None] | None = None,
    say: Callable[[str], None] = lambda _: None,
) -> BatchReport:
    """Plan every request of ``path`` not yet planned in ``out``; the report of this run.
    ``deadline_s`` is the hard limit per plan [s] (default: the request's own deadline plus
    DEADLINE_GRACE_S, and SIMULATION_ALLOWANCE_S with ``config.simulate``)."""
    t0 = time.monotonic()
    s = scan(path, strict)
    for b in s.bad:
        say(f"{path}:{b.line}: skipped: {b.message}")
    output = BatchOutput(out)
    try:
        output.reject(s.bad)
        already = len(s.ids & output.done)
        state = Progress(todo=len(s.ids) - already)
        if state.todo:
            prepare_models(s.fingers, config, say)
        inflight: dict[str, Task] = {}

        def tasks() -> Iterator[Task]:
            seen: set[str] = set()
            for item in read_tasks(path):
                if isinstance(item, BadLine) or item.plan_id in seen:
                    continue
                seen.add(item.plan_id)
                if item.plan_id not in output.done:
                    inflight[item.plan_id] = item
                    yield item

        def deadline_of(task: Task) -> float:
            if deadline_s is not None:
                return deadline_s
            extra = SIMULATION_ALLOWANCE_S if config.simulate else 0.0
            return task.deadline_s + DEADLINE_GRACE_S + extra

        if progress is not None:
            progress(state)
        if state.todo:
            # closing: the workers stop here (Ctrl-C included), not when the generator is
            # collected
            with contextlib.closing(engine_of().run(tasks(), deadline_of)) as outcomes:
                for outcome in outcomes:
                    output.add(inflight.pop(outcome.plan_id), outcome)
                    if outcome.plan is None:
                        state.failed += 1
                        say(f"plan {outcome.plan_id} failed ({outcome.failure}): {outcome.detail}")
                    else:
                        state.planned += 1
                    if progress is not None:
                        progress(state)
    finally:
        output.close()
    return BatchReport(
        len(s.ids),
        already,
        state.planned,
        state.failed,
        tuple(s.bad),
        s.duplicates,
        time.monotonic() - t0,
    )

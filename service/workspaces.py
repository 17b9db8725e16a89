"""Workspace models built off the event loop and before any plan's deadline starts: the
bundled hands' at startup (the warm-up), any other hand's before its first plan runs.

A build runs in its own process (``service.worker_task``: one at a time, killed past
``build_timeout_s``); every job that needs a model being built waits for that build and
shares its outcome. A model already in the cache costs a ``stat``, no process.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing as mp
import os
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from robot_models.hand import Hand
from robot_models.registry import hand_entries, load_hand
from robot_models.workspace import BuildParameters
from robot_models.workspace.cache import cache_key
from service.errors import FailureKind, failure_kind
from service.settings import Settings, uploads_folder
from service.worker import exit_when_gone  # the same orphan guard as a plan worker's
from service.worker_task import run_in_worker

log = logging.getLogger(__name__)


class BuildFailedError(Exception):
    """A workspace build that did not end with a model in the cache."""

    def __init__(self, kind: FailureKind, detail: str) -> None:
        super().__init__(detail)
        self.kind, self.detail = kind, detail


@dataclass(frozen=True)
class Built:
    seconds: float


def build_worker(
    conn: Connection,
    hand_name: str,
    finger: str,
    cache_dir: str,
    samples: int,
    resolution: float,
    server_pid: int,
    uploads_dir: str,
) -> None:
    """Load or build one finger's model into the cache; answer Built or (kind, detail)."""
    threading.Thread(target=exit_when_gone, args=(server_pid,), daemon=True).start()
    reply: Built | tuple[FailureKind, str]
    try:
        from robot_models.registry import add_spec_dir
        from robot_models.workspace import load_or_build

        add_spec_dir(Path(uploads_dir))
        t0 = time.perf_counter()
        params = BuildParameters(resolution=resolution, samples=samples)
        load_or_build(load_hand(hand_name), finger, cache_dir, params, lambda f, m: None)
        reply = Built(time.perf_counter() - t0)
    except Exception as exc:  # reported to the jobs that wait, never raised in the server
        kind = failure_kind(exc)
        if kind is FailureKind.INTERNAL:
            log.exception("workspace build of %s %s", hand_name, finger)
            reply = (kind, f"the workspace build of {hand_name} {finger} failed; it was logged")
        else:
            reply = (kind, f"the workspace model of {hand_name} {finger}: {exc}")
    try:
        conn.send(reply)
    finally:
        conn.close()


def cache_file(hand: Hand, finger: str, cache_dir: Path, params: BuildParameters) -> Path:
    """Where the cache keeps this finger's model: the file name load_or_build uses."""
    key = cache_key(hand, hand.finger(finger), params)
    return cache_dir / f"workspace-{hand.name}-{finger}-{key}.npz"


class Workspaces:
    def __init__(self, settings: Settings, ctx: mp.context.ForkServerContext) -> None:
        self.settings, self._ctx = settings, ctx
        self.params = BuildParameters(
            resolution=settings.workspace_resolution, samples=settings.workspace_samples
        )
        self._builds: dict[tuple[str, str, str], asyncio.Task[None]] = {}
        self._one_at_a_time = asyncio.Semaphore(1)
        self.warm_up: asyncio.Task[None] | None = None

    def cached(self, hand: Hand, finger: str) -> bool:
        return cache_file(hand, finger, self.settings.cache_dir, self.params).is_file()

    @property
    def warming(self) -> bool:
        return self.warm_up is not None and not self.warm_up.done()

    def start_warm_up(self) -> None:
        """Build the bundled hands' missing models in the background."""
        names = [n for n, e in hand_entries().items() if e.source != "uploaded" and e.available]
        self.warm_up = asyncio.create_task(self._warm(names))

    async def _warm(self, names: Iterable[str]) -> None:
        for name in names:
            try:
                await self.ensure(name, load_hand(name).finger_names)
            except BuildFailedError as exc:
                log.warning("warm-up of %s: %s", name, exc.detail)

    async def ensure(self, hand_name: str, fingers: Iterable[str]) -> None:
        """Return once every finger's model is in the cache (BuildFailedError otherwise)."""
        hand = load_hand(hand_name)
        for finger in fingers:
            if self.cached(hand, finger):
                continue
            key = (hand.name, hand.digest, finger)
            task = self._builds.get(key)
            if task is None or task.done():
                task = asyncio.create_task(self._build(hand.name, finger))
                task.add_done_callback(_retrieved)
                self._builds[key] = task
            # Shielded: a waiting job that is cancelled does not cancel a shared build.
            await asyncio.shield(task)

    async def _build(self, hand_name: str, finger: str) -> None:
        async with self._one_at_a_time:
            if self.cached(load_hand(hand_name), finger):
                return
            s, what = self.settings, f"the workspace build of {hand_name} {finger}"
            reply = await run_in_worker(
                self._ctx,
                build_worker,
                (
                    hand_name,
                    finger,
                    str(s.cache_dir),
                    s.workspace_samples,
                    s.workspace_resolution,
                    os.getpid(),
                    str(uploads_folder(s)),
                ),
                timeout_s=s.build_timeout_s,
                on_death=lambda exitcode: BuildFailedError(
                    FailureKind.WORKER_DIED, f"{what} died (exit code {exitcode})"
                ),
                on_timeout=lambda: BuildFailedError(
                    FailureKind.DEADLINE, f"{what} ran past {s.build_timeout_s:g} s and was stopped"
                ),
            )
            if not isinstance(reply, Built):
                raise BuildFailedError(*reply)
            log.info("workspace model %s %s built in %.1f s", hand_name, finger, reply.seconds)

    async def shutdown(self) -> None:
        tasks = [t for t in (self.warm_up, *self._builds.values()) if t is not None]
        for t in tasks:
            t.cancel()
        for t in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t


def _retrieved(task: asyncio.Task[None]) -> None:
    """Mark a build's exception as seen (the jobs that waited got it)."""
    if not task.cancelled():
        task.exception()

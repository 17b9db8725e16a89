"""service.worker_task.run_in_worker against real worker processes (forkserver, as the
service's callers start them, and spawn): the reply, a death, a timeout, a cancel, and an
event loop that stays free while it waits."""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import os
import signal
import time
from multiprocessing.connection import Connection
from pathlib import Path

import pytest

from service.worker_task import Context, run_in_worker


class DiedError(Exception):
    def __init__(self, exitcode: int | None) -> None:
        super().__init__(f"died (exit code {exitcode})")
        self.exitcode = exitcode


class TimedOutError(Exception):
    pass


# The workers: module-level, so that a forkserver or spawn child can import them.


def echo(conn: Connection, value: object, delay: float) -> None:
    time.sleep(delay)
    conn.send(("echo", value))
    conn.close()


def exit_with(conn: Connection, code: int) -> None:
    os._exit(code)


def kill_self(conn: Connection) -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def sleep_forever(conn: Connection, pid_file: str) -> None:
    Path(pid_file).write_text(str(os.getpid()))
    time.sleep(600)
    conn.send("too late")


def close_and_linger(conn: Connection, pid_file: str) -> None:
    conn.close()
    Path(pid_file).write_text(str(os.getpid()))
    time.sleep(600)


def _run(ctx: Context, target, args, timeout_s: float = 30.0):
    return run_in_worker(
        ctx, target, args, timeout_s=timeout_s, on_death=DiedError, on_timeout=TimedOutError
    )


def _gone(pid: int) -> bool:
    """The process no longer runs (absent, or a zombie waiting for its parent)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "\nState:\tZ" in status


async def _pid(pid_file: Path, within: float = 30.0) -> int:
    stop = time.monotonic() + within
    while not (pid_file.is_file() and pid_file.read_text()):
        assert time.monotonic() < stop, "the worker never started"
        await asyncio.sleep(0.01)
    return int(pid_file.read_text())


def _ours(target) -> list:
    return [p for p in mp.active_children() if getattr(p, "_target", None) is target]


@pytest.fixture(params=["forkserver", "spawn"])
def ctx(request: pytest.FixtureRequest) -> Context:
    return mp.get_context(request.param)  # type: ignore[return-value]


@pytest.fixture
def forkserver() -> Context:
    return mp.get_context("forkserver")


def test_the_reply_comes_back(ctx: Context) -> None:
    assert asyncio.run(_run(ctx, echo, ({"a": [1, 2]}, 0.0))) == ("echo", {"a": [1, 2]})
    assert not _ours(echo)


def test_a_reply_sent_just_before_exit_counts(forkserver: Context) -> None:
    """The worker replies and exits at once: the reply, never a death."""
    for _ in range(5):
        assert asyncio.run(_run(forkserver, echo, (7, 0.0))) == ("echo", 7)


@pytest.mark.parametrize(("target", "args", "code"), [(exit_with, (3,), 3), (kill_self, (), -9)])
def test_a_worker_that_ends_without_replying_is_the_death_error(
    ctx: Context, target, args, code: int
) -> None:
    with pytest.raises(DiedError) as err:
        asyncio.run(_run(ctx, target, args))
    assert err.value.exitcode == code
    assert not _ours(target)


def test_a_worker_past_its_timeout_is_killed(forkserver: Context, tmp_path: Path) -> None:
    pid_file = tmp_path / "pid"

    async def main() -> None:
        t0 = time.monotonic()
        with pytest.raises(TimedOutError):
            await _run(forkserver, sleep_forever, (str(pid_file),), timeout_s=1.0)
        assert time.monotonic() - t0 < 10.0

    asyncio.run(main())
    assert _gone(int(pid_file.read_text()))
    assert not _ours(sleep_forever)


def test_a_worker_that_closes_its_pipe_is_dead_to_the_caller(
    forkserver: Context, tmp_path: Path
) -> None:
    """EOF without a reply is a death even while the process lingers: it is killed."""
    pid_file = tmp_path / "pid"
    with pytest.raises(DiedError):
        asyncio.run(_run(forkserver, close_and_linger, (str(pid_file),)))
    assert _gone(int(pid_file.read_text()))


def test_cancelling_the_wait_kills_the_worker(forkserver: Context, tmp_path: Path) -> None:
    pid_file = tmp_path / "pid"

    async def main() -> int:
        task = asyncio.create_task(_run(forkserver, sleep_forever, (str(pid_file),)))
        pid = await _pid(pid_file)
        assert not _gone(pid)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        return pid

    assert _gone(asyncio.run(main()))
    assert not _ours(sleep_forever)


def test_cancelling_during_the_start_kills_the_worker(forkserver: Context, tmp_path: Path) -> None:
    """Cancelled while the process is being started (in a thread): it is killed once it
    has started, never left running."""

    async def main() -> None:
        task = asyncio.create_task(_run(forkserver, sleep_forever, (str(tmp_path / "pid"),)))
        await asyncio.sleep(0)  # the task is in its start now
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(main())
    assert not _ours(sleep_forever)
    if (tmp_path / "pid").is_file():
        assert _gone(int((tmp_path / "pid").read_text()))


def test_the_event_loop_stays_free_while_it_waits(forkserver: Context) -> None:
    """A coroutine ticking every 10 ms never waits 100 ms while workers start, run, reply,
    die and time out."""

    async def main() -> float:
        gaps: list[float] = []
        done = asyncio.Event()

        async def tick() -> None:
            last = time.perf_counter()
            while not done.is_set():
                await asyncio.sleep(0.01)
                now = time.perf_counter()
                gaps.append(now - last)
                last = now

        ticker = asyncio.create_task(tick())
        assert await _run(forkserver, echo, ("slow", 0.5)) == ("echo", "slow")
        with pytest.raises(DiedError):
            await _run(forkserver, exit_with, (1,))
        with pytest.raises(TimedOutError):
            await _run(forkserver, echo, ("never", 5.0), timeout_s=0.3)
        done.set()
        await ticker
        assert len(gaps) > 20
        return max(gaps)

    assert asyncio.run(main()) < 0.1

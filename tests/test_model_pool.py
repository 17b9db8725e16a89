"""The model pool's stop: bounded, and nothing of it left running."""

from __future__ import annotations

import os
import time

from service.model_pool import ModelPool


def test_a_busy_model_process_is_killed_at_the_stop_s_bound(tmp_path) -> None:
    """A process still working when the pool stops is killed after the bound, not waited for
    (its task sleeps 600 s); an idle pool's stop joins its process at once."""
    pool = ModelPool(1, tmp_path)
    busy = pool._pool.submit(time.sleep, 600)
    for _ in range(600):  # the process started and took the task
        if busy.running():
            break
        time.sleep(0.05)
    assert busy.running()
    processes = list(pool._pool._processes.values())
    assert len(processes) == 1
    t0 = time.monotonic()
    pool.shutdown(timeout_s=1.0)
    assert time.monotonic() - t0 < 30
    processes[0].join(timeout=10)
    assert not processes[0].is_alive()

    idle = ModelPool(1, tmp_path)
    assert idle._pool.submit(os.getpid).result(timeout=120) > 0
    (process,) = idle._pool._processes.values()
    t0 = time.monotonic()
    idle.shutdown(timeout_s=60.0)
    assert time.monotonic() - t0 < 30
    assert not process.is_alive()

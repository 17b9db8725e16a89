"""The service under hostile load, against real uvicorn servers on loopback: the event loop
never stalls, the queue is bounded, concurrent identical requests get the plan, a deleted
plan is a 410, a broken store is reported (never a crash), a workspace build is never
charged to a plan's deadline, nor is a fallback solve allowed past it, and an arm's reach is
part of the plan's status."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest

from service.examples import examples_dir
from tests.helpers import no_client_gc
from tests.server import Server

PROBLEM = "application/problem+json"


def body(name: str) -> dict:
    return json.loads((examples_dir() / f"{name}.json").read_text())


def long_plan(max_iterations: int, friction: float = 0.05) -> dict:
    """A plan that runs for seconds (the Allegro hand on the cylinder with too little
    friction to close: every start is planned); its id changes with both arguments."""
    doc = body("allegro_cylinder")
    doc["friction"] = friction
    doc["options"] = {"max_iterations": max_iterations, "deadline_s": 300}
    return doc


def server(tmp: Path, cache: Path, samples: int, **env: object) -> Server:
    s = Server(tmp / "db.sqlite3", cache, samples)
    s.env.update({f"GRASP_SOCIETY_{k.upper()}": str(v) for k, v in env.items()})
    return s.start()


def is_problem(r: httpx.Response, status: int) -> bool:
    return r.status_code == status and r.headers["content-type"] == PROBLEM


def wait_state(url: str, state: str, timeout: float = 120) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        r = httpx.get(url)
        if r.status_code == 202 and r.json()["state"] == state:
            return
        time.sleep(0.05)
    raise AssertionError(f"{url} never {state}")


@pytest.fixture(scope="module")
def live(tmp_path_factory, workspace_cache) -> Iterator[Server]:
    cache, params = workspace_cache
    s = server(tmp_path_factory.mktemp("hostile"), cache, params.samples)
    end = time.monotonic() + 600
    while httpx.get(s.url + "/healthz").json()["status"] == "warming":  # models built
        assert time.monotonic() < end, "the warm-up did not end"
        time.sleep(0.2)
    yield s
    s.stop()


def _quiet(url: str, answers: int = 20, within: float = 0.02, timeout: float = 30.0) -> None:
    """Wait until ``answers`` consecutive /healthz answers each take under ``within`` [s]:
    the machine and the server at rest before a stall probe starts timing."""
    end, run = time.monotonic() + timeout, 0
    with httpx.Client(base_url=url, timeout=5) as c:
        while run < answers:
            assert time.monotonic() < end, "the server never answered promptly at rest"
            t0 = time.perf_counter()
            c.get("/healthz")
            run = run + 1 if time.perf_counter() - t0 < within else 0
            time.sleep(0.01)


def test_healthz_answers_within_100_ms_while_the_worst_requests_run(live) -> None:
    """An event-loop stall probe: /healthz every 10 ms while figures render, packets are
    computed (IK), a body near the size limit is parsed and plans run; no answer takes
    100 ms or more, and none of the load is a 5xx. Timed from a server at rest (``_quiet``),
    with the test process's garbage collector off (``no_client_gc``)."""
    fig5 = httpx.post(live.url + "/v1/plans", json=body("fig5_index_isotropic"), timeout=120)
    assert fig5.status_code == 201, fig5.text
    loc = live.url + fig5.headers["location"]
    big = body("fig4_two_sites")
    big["pad"] = "x" * 900_000  # an unknown field, parsed and refused (422)
    latencies: list[float] = []
    done = threading.Event()
    _quiet(live.url)  # what earlier tests left running (their servers' workers) is done

    def probe() -> None:
        with httpx.Client(base_url=live.url, timeout=5) as c:
            while not done.is_set():
                t0 = time.perf_counter()
                assert c.get("/healthz").status_code == 200
                latencies.append(time.perf_counter() - t0)
                time.sleep(0.01)

    def load(k: int) -> int:
        with httpx.Client(timeout=300) as c:
            if k % 4 == 0:
                return c.get(loc + "/figure.png").status_code
            if k % 4 == 1:
                return c.get(loc + "/commands", params={"format": "val2", "arm": "ur5"}).status_code
            if k % 4 == 2:
                return c.post(live.url + "/v1/plans", json=big).status_code
            doc = body("fig7_thumb_index")
            doc["friction"] = 0.5 + 0.01 * k  # a new plan each time
            return c.post(live.url + "/v1/plans", json=doc).status_code

    with no_client_gc():
        prober = threading.Thread(target=probe)
        prober.start()
        try:
            time.sleep(0.2)
            with ThreadPoolExecutor(6) as ex:
                codes = list(ex.map(load, range(12)))
        finally:
            done.set()
            prober.join()
    assert all(c < 500 for c in codes), codes
    assert codes.count(201) == 3 and codes.count(422) == 3
    assert len(latencies) > 20 and max(latencies) < 0.1, f"longest {max(latencies):.3f} s"


def test_a_full_queue_is_a_503_with_retry_after(tmp_path, workspace_cache) -> None:
    """With one plan process and one place in the queue, a third plan is refused, sync or
    async alike (503 problem, Retry-After in whole seconds); a request identical to an
    admitted one joins it; once the queue drains, plans are accepted again."""
    cache, params = workspace_cache
    s = server(tmp_path, cache, params.samples, workers=1, max_queued=1)
    try:
        with httpx.Client(base_url=s.url, timeout=120) as c:
            asynchronous = {"Prefer": "respond-async"}
            first = c.post("/v1/plans", json=long_plan(5000), headers=asynchronous)
            second = c.post("/v1/plans", json=long_plan(5001), headers=asynchronous)
            assert first.status_code == second.status_code == 202
            third = c.post("/v1/plans", json=long_plan(5002), headers=asynchronous)
            sync = c.post("/v1/plans", json=body("fig4_two_sites"))
            for r in (third, sync):
                assert is_problem(r, 503) and int(r.headers["retry-after"]) >= 1, r.text
            again = c.post("/v1/plans", json=long_plan(5000), headers=asynchronous)
            assert again.status_code == 202 and again.json()["id"] == first.json()["id"]
            for r in (first, second):
                assert c.delete(r.headers["location"]).json()["state"] == "cancelled"
            assert c.post("/v1/plans", json=body("fig4_two_sites")).status_code == 201
    finally:
        s.stop()


def test_8_identical_sync_posts_all_get_the_plan(live) -> None:
    """Nobody asked for async: all 8 wait for the one plan and get it (201, one id)."""
    doc = body("fig7_thumb_index")
    doc["friction"] = 0.45  # not planned before on this server

    def post(_: int) -> httpx.Response:
        return httpx.post(live.url + "/v1/plans", json=doc, timeout=300)

    with ThreadPoolExecutor(8) as ex:
        answers = list(ex.map(post, range(8)))
    assert [r.status_code for r in answers] == [201] * 8
    assert len({r.headers["location"] for r in answers}) == 1
    assert all(r.json() == answers[0].json() for r in answers)


def test_a_sync_post_whose_plan_is_deleted_gets_410(live) -> None:
    """DELETE from another client while a synchronous POST waits: the POST is answered a
    410 problem (the plan was cancelled), not a bare 500."""
    doc = long_plan(5000, friction=0.06)
    with ThreadPoolExecutor(1) as ex:
        pending = ex.submit(httpx.post, live.url + "/v1/plans", json=doc, timeout=300)
        time.sleep(0.3)
        job = httpx.post(live.url + "/v1/plans", json=doc, headers={"Prefer": "respond-async"})
        wait_state(live.url + job.headers["location"], "running")
        assert httpx.delete(live.url + job.headers["location"]).json()["state"] == "cancelled"
        r = pending.result()
    assert is_problem(r, 410) and r.json()["title"] == "Plan cancelled", r.text


def _read_only(path: Path) -> None:
    """Not writable, for root too (immutable; chattr): undone by _writable."""
    path.chmod(0o444)
    if os.geteuid() == 0:
        if shutil.which("chattr") is None:
            pytest.skip("root without chattr: a read-only file cannot be made")
        subprocess.run(["chattr", "+i", str(path)], check=True)


def _writable(folder: Path) -> None:
    for f in folder.iterdir():
        if os.geteuid() == 0 and shutil.which("chattr"):
            subprocess.run(["chattr", "-i", str(f)], check=False)
        f.chmod(0o644)


def test_a_broken_store_is_reported_and_refuses_writes(tmp_path, workspace_cache) -> None:
    """One server, its store broken three ways. A -shm file truncated and made read-only is
    never mapped (the WAL index lives in the server's memory): plans go on (it was a
    SIGBUS). The WAL made read-only, then the database file deleted: /healthz is a 503
    problem naming the file, a new plan a 503 problem, plans already made are still served
    (a writable WAL again: ok again). The server lives throughout."""
    cache, params = workspace_cache
    db = tmp_path / "db" / "db.sqlite3"
    db.parent.mkdir()
    shm, wal = db.with_name(db.name + "-shm"), db.with_name(db.name + "-wal")
    s = Server(db, cache, params.samples).start()
    doc = body("fig4_two_sites")

    def plan(friction: float) -> httpx.Response:
        doc["friction"] = friction
        return c.post("/v1/plans", json=doc)

    try:
        with httpx.Client(base_url=s.url, timeout=120) as c:
            made = plan(0.5)
            assert made.status_code == 201
            shm.write_bytes(b"")
            _read_only(shm)
            assert plan(0.4).status_code == 201 and c.get("/healthz").status_code == 200
            for fault in ("wal", "deleted"):
                if fault == "wal":
                    _read_only(wal)
                else:
                    _writable(db.parent)
                    assert c.get("/healthz").status_code == 200  # the WAL is writable again
                    db.unlink()
                health, new = c.get("/healthz"), plan(0.3)
                name = wal.name if fault == "wal" else db.name
                assert is_problem(health, 503) and name in health.json()["detail"]
                assert is_problem(new, 503) and name in new.json()["detail"]
                assert c.get(made.headers["location"]).json() == made.json()
                assert s.proc is not None and s.proc.poll() is None
    finally:
        _writable(db.parent)
        s.stop()


def test_kill_9_loses_no_job(tmp_path, workspace_cache) -> None:
    """kill -9 of the server with plans done, one running and two queued: after a restart
    every plan is served as it was and every other job is failed with its reason (none is
    lost or stuck), in the exclusive WAL store."""
    cache, params = workspace_cache
    s = server(tmp_path, cache, params.samples, workers=1)
    try:
        done = []
        for k in range(3):
            doc = body("fig4_two_sites")
            doc["friction"] = 0.3 + 0.1 * k
            done.append(httpx.post(s.url + "/v1/plans", json=doc, timeout=120))
        assert [r.status_code for r in done] == [201] * 3
        jobs = [
            httpx.post(
                s.url + "/v1/plans", json=long_plan(5000 + k), headers={"Prefer": "respond-async"}
            )
            for k in range(3)
        ]
        wait_state(s.url + jobs[0].headers["location"], "running")
        s.stop(kill=True)
        s.start()
        for r in done:
            assert httpx.get(s.url + r.headers["location"]).json() == r.json()
        for r in jobs:
            g = httpx.get(s.url + r.headers["location"])
            assert is_problem(g, 500) and "stopped" in g.json()["detail"]
    finally:
        s.stop()


def test_the_first_plan_on_an_empty_cache_is_not_charged_the_build(tmp_path) -> None:
    """An empty workspace cache: the server answers at once, warming (building the bundled
    hands' models); a four-finger plan with a 1 s deadline and a 2 s hard stop, posted then,
    waits for the models (seconds) and is planned (201), where charging the build to its
    deadline was a 504. Its hand's models are then in the cache."""
    from robot_models.registry import load_hand
    from robot_models.workspace import BuildParameters
    from service.workspaces import cache_file

    cache, samples = tmp_path / "cache", 2**10
    s = server(tmp_path, cache, samples, deadline_grace_s=1)
    try:
        assert httpx.get(s.url + "/healthz").json()["status"] == "warming"
        doc = body("fig7_four_fingers")
        doc["options"] = {"deadline_s": 1}
        t0 = time.monotonic()
        r = httpx.post(s.url + "/v1/plans", json=doc, timeout=300)
        waited = time.monotonic() - t0
        assert r.status_code == 201, r.text
        assert waited > 2, "the models were built in less than the deadline: no proof"
    finally:
        s.stop()
    hand, params = load_hand("utah_mit"), BuildParameters(samples=samples)
    assert all(cache_file(hand, f, cache, params).is_file() for f in hand.finger_names)


def test_the_fallback_solve_keeps_to_the_plan_deadline(monkeypatch) -> None:
    """Every first task-error solve faults, and each fallback solve takes the time limit it
    is given (up to 5 s, as SCS does): the plan still ends by its deadline (0.5 s), every
    fallback limited to what was left of it (in process: the faults are stand-ins)."""
    import solvers.programs.conic as conic
    import solvers.subproblems.task_error as task_error
    from schemas.plan import PlanRequest
    from service.planning import plan_problem
    from solvers.programs.status import SolveInfo, SolveStatus
    from solvers.society.conditioning_agent import ConditioningAgent

    real = conic.ConicProgram.solve
    limits: list[tuple[float, float | None]] = []

    def faulty(self, options):
        sol = real(self, options)
        info = SolveInfo(SolveStatus.ERROR, "clarabel", message="fault")
        return conic.ConicSolution(sol.x * np.nan, sol.z, sol.s, info)

    def slow_scs(problem, options):
        limits.append((time.perf_counter(), options.time_limit_s))
        time.sleep(min(options.time_limit_s or 5.0, 5.0))
        return SolveInfo(SolveStatus.TIME_LIMIT, "scs", message="time limit")

    monkeypatch.setattr(conic.ConicProgram, "solve", faulty)
    monkeypatch.setattr(task_error, "solve_cvxpy", slow_scs)
    doc = body("fig4_two_sites")
    doc["options"] = {"deadline_s": 0.5}
    agent = ConditioningAgent(plan_problem(PlanRequest.model_validate(doc), None))
    t0 = time.perf_counter()
    plan = agent.run()
    assert time.perf_counter() - t0 < 0.5 + 0.3
    assert plan.status == "infeasible" and limits  # every solve faulted
    assert agent.model.deadline is not None
    for started, limit in limits:  # (the limit is computed just before the solve starts)
        assert limit is not None and started + limit <= agent.model.deadline + 0.05


def test_an_arm_that_cannot_reach_makes_the_plan_unreachable(live) -> None:
    """The object 1000 m away, the PUMA named: the plan ends unreachable and says why, as
    /commands says reachable: false; the same request without an arm is planned as before,
    and a reachable pose keeps its status."""
    far = body("fig5_index_isotropic")
    far["object"]["pose"]["position"] = [1000.0, 0.0, 0.3]
    armless = httpx.post(live.url + "/v1/plans", json=far, timeout=120)
    far["arm"] = "puma560"
    r = httpx.post(live.url + "/v1/plans", json=far, timeout=120)
    assert armless.status_code == r.status_code == 201
    plan, before = r.json(), armless.json()
    assert before["status"] == "best_effort" and plan["status"] == "unreachable"
    assert plan["message"].startswith("the arm puma560 cannot reach the hand pose")
    for k in ("hand_pose", "contacts", "fingers", "metrics", "forces", "trajectory"):
        assert plan[k] == before[k]
    commands = httpx.get(live.url + r.headers["location"] + "/commands", timeout=60).json()
    assert commands["arm"]["reachable"] is False
    near = body("fig5_index_isotropic")
    near["arm"] = "puma560"
    ok = httpx.post(live.url + "/v1/plans", json=near, timeout=120).json()
    assert ok["status"] == "best_effort"

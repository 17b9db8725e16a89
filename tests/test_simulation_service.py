"""Simulations over HTTP (a live uvicorn server on loopback) and on the command line: a job
like plans, persisted with the plan, deterministic, bad input as problems."""

from __future__ import annotations

import json
import time

import httpx
import pytest

from service.examples import examples_dir
from service.store import Store
from tests.server import Server

EX = examples_dir()
STATUSES = {"held", "slipped", "dropped", "unstable", "time_limit", "error"}
QUICK = {"options": {"push_time": 0.2, "settle_time": 0.2}}


def body(name: str) -> dict:
    return json.loads((EX / f"{name}.json").read_text())


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    return tmp_path_factory.mktemp("simdb") / "plans.sqlite3"


@pytest.fixture(scope="module")
def server(db, workspace_cache):
    cache, params = workspace_cache
    s = Server(db, cache, params.samples).start()
    yield s
    s.stop()


@pytest.fixture(scope="module")
def plan_id(server) -> str:
    doc = body("fig7_three_fingers")
    doc["options"] = {"deadline_s": 300}  # a loaded machine must not end it
    r = httpx.post(server.url + "/v1/plans", json=doc, timeout=400)
    assert r.status_code == 201, r.text
    return r.json()["id"]


@pytest.fixture(scope="module")
def simulated(server, plan_id) -> httpx.Response:
    return httpx.post(f"{server.url}/v1/plans/{plan_id}/simulations", json=QUICK, timeout=120)


@pytest.mark.slow
def test_a_plan_is_simulated_and_its_result_is_kept(server, plan_id, simulated) -> None:
    """201 with the result and its Location; GET there serves the same JSON."""
    assert simulated.status_code == 201, simulated.text
    sim = simulated.json()
    assert sim["plan_id"] == plan_id and sim["status"] in STATUSES
    assert [d["direction"] for d in sim["directions"]] == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert sim["held_all"] == all(d["held"] for d in sim["directions"])
    assert sim["held_all"] == (sim["status"] == "held")
    assert sim["commanded_force"] and sim["friction"] == 0.5
    assert sim["mass"] == 0.1  # the request gives none: the documented default
    assert set(sim["touched"]) <= {"thumb", "index", "middle"}
    loc = simulated.headers["location"]
    assert loc == f"/v1/plans/{plan_id}/simulations/{sim['id']}"
    again = httpx.get(server.url + loc, timeout=10)
    assert again.status_code == 200 and again.json() == sim


@pytest.mark.slow
def test_the_same_plan_and_options_give_the_same_simulation(server, plan_id, simulated) -> None:
    r = httpx.post(f"{server.url}/v1/plans/{plan_id}/simulations", json=QUICK, timeout=120)
    assert r.status_code == 201 and r.json() == simulated.json()


@pytest.mark.slow
def test_respond_async_gives_a_job_to_poll(server, plan_id, simulated) -> None:
    doc = {"options": {"push_time": 0.1, "settle_time": 0.1, "thresholds": "dexgraspbench"}}
    r = httpx.post(
        f"{server.url}/v1/plans/{plan_id}/simulations",
        json=doc,
        headers={"Prefer": "respond-async"},
        timeout=60,
    )
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["state"] == "running" and r.headers["location"] == job["location"]
    deadline = time.monotonic() + 120
    while (g := httpx.get(server.url + job["location"], timeout=10)).status_code == 202:
        assert time.monotonic() < deadline
        time.sleep(0.2)
    assert g.status_code == 200, g.text
    sim = g.json()
    assert sim["options"]["thresholds"] == "dexgraspbench"
    assert all(d["held"] == d["held_dexgraspbench"] for d in sim["directions"])
    listed = httpx.get(f"{server.url}/v1/plans/{plan_id}/simulations", timeout=10).json()
    assert {s["id"] for s in listed} == {sim["id"], simulated.json()["id"]}


@pytest.mark.slow
def test_bad_input_is_a_problem_never_a_500(server, plan_id) -> None:
    url = server.url + "/v1/plans"
    missing = httpx.post(f"{url}/0000000000000000/simulations", json={}, timeout=10)
    assert missing.status_code == 404
    assert missing.headers["content-type"] == "application/problem+json"
    bad = httpx.post(
        f"{url}/{plan_id}/simulations", json={"options": {"push_time": -1}}, timeout=10
    )
    assert bad.status_code == 422
    assert bad.headers["content-type"] == "application/problem+json"
    unknown = httpx.get(f"{url}/{plan_id}/simulations/ffffffffffffffff", timeout=10)
    assert unknown.status_code == 404
    assert httpx.get(f"{url}/0000000000000000/simulations", timeout=10).status_code == 404


@pytest.mark.slow
def test_a_simulation_is_persisted_with_its_plan(server, db, plan_id, simulated) -> None:
    """Stopped, the server leaves the simulation in its store, beside the plan."""
    server.stop()
    store = Store(db)
    try:
        row = store.get_simulation(simulated.json()["id"])
        assert row is not None and row.plan_id == plan_id and row.state == "done"
        assert row.result is not None and json.loads(row.result) == simulated.json()
        assert store.get(plan_id) is not None
    finally:
        store.close()


@pytest.mark.slow
def test_the_plan_option_and_the_command_line(tmp_path, workspace_cache) -> None:
    """options.simulate puts the result in the plan; ``simulate PLAN --request REQ``
    executes a stored plan (exit 0 iff held); a plan without its request is exit 2."""
    from tests.test_cli import run

    cache, params = workspace_cache
    env = {
        "GRASP_SOCIETY_CACHE_DIR": str(cache),
        "GRASP_SOCIETY_WORKSPACE_SAMPLES": str(params.samples),
    }
    doc = body("fig7_three_fingers")
    doc["options"] = {"deadline_s": 300, "simulate": QUICK["options"]}
    req = tmp_path / "req.json"
    req.write_text(json.dumps(doc))
    out = run("plan", str(req), "--out", str(tmp_path / "plan.json"), env=env)
    assert out.returncode in (0, 1), out.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    sim = plan["simulation"]
    assert sim["plan_id"] == plan["id"] and sim["status"] in STATUSES
    assert sim["options"]["push_time"] == QUICK["options"]["push_time"]
    res = run(
        "simulate",
        str(tmp_path / "plan.json"),
        "--request",
        str(req),
        "--push-time",
        "0.2",
        "--out",
        str(tmp_path / "result.json"),
        env=env,
    )
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["plan_id"] == plan["id"] and len(result["directions"]) == 6
    assert res.returncode == (0 if result["status"] == "held" else 1), res.stderr
    bare = run("simulate", str(tmp_path / "plan.json"), env=env)
    assert bare.returncode == 2 and "--request" in bare.stderr

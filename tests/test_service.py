"""The REST service against a real uvicorn server on loopback."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest

from robot_models.registry import load_arm, load_hand
from service.examples import examples_dir
from solvers.society.commands import DEFAULT_MOUNT
from tests.server import Server

EX = examples_dir()


@pytest.fixture(scope="module")
def server(tmp_path_factory, workspace_cache):
    cache, params = workspace_cache
    db = tmp_path_factory.mktemp("db") / "plans.sqlite3"
    s = Server(db, cache, params.samples).start()
    yield s
    s.stop()


def body(name: str) -> dict:
    return json.loads((EX / f"{name}.json").read_text())


def long_plan(max_iterations: int) -> dict:
    """A plan that runs for seconds: the Allegro hand on the cylinder with too little
    friction to close, so every start is planned (its id differs from the example's)."""
    doc = body("allegro_cylinder")
    doc["friction"] = 0.05
    doc["options"] = {"max_iterations": max_iterations, "deadline_s": 300}
    return doc


@pytest.fixture(scope="module")
def fig5(server):
    r = httpx.post(server.url + "/v1/plans", json=body("fig5_index_isotropic"), timeout=120)
    assert r.status_code == 201, r.text
    return r


def test_health_models_solvers(server) -> None:
    # warming: the bundled hands' workspace models are still being built at startup
    assert httpx.get(server.url + "/healthz").json()["status"] in ("ok", "warming")
    hands = {h["name"]: h for h in httpx.get(server.url + "/v1/models/hands").json()}
    assert [f["name"] for f in hands["utah_mit"]["fingers"]] == ["thumb", "index", "middle", "ring"]
    assert httpx.get(server.url + "/v1/models/hands/allegro").json()["palm_frame"] == "palm_link"
    arms = {a["name"] for a in httpx.get(server.url + "/v1/models/arms").json()}
    assert {"puma560", "panda", "ur5"} <= arms
    solvers = {s["name"]: s for s in httpx.get(server.url + "/v1/solvers").json()}
    assert solvers["clarabel"]["paths"] == ["direct", "cvxpy"]


def test_plan_then_fetch(server, fig5) -> None:
    loc = fig5.headers["location"]
    plan = fig5.json()
    assert plan["status"] == "best_effort" and loc == f"/v1/plans/{plan['id']}"
    again = httpx.get(server.url + loc)
    assert again.status_code == 200 and again.json() == plan


@pytest.fixture(scope="module")
def fig7(server):
    r = httpx.post(server.url + "/v1/plans", json=body("fig7_four_fingers"), timeout=120)
    assert r.status_code == 201, r.text
    return r


def test_command_packet_invariants(server, fig7) -> None:
    """K (x_cmd - contact) = force, the plan's grip force in palm coordinates; the hand frame
    and each finger's FK reach the contact (offset by radius + margin along the normal); the
    arm's FK at its joints, composed with the mount, is the hand frame."""
    plan = fig7.json()
    assert plan["status"] == "met"
    r = httpx.get(server.url + fig7.headers["location"] + "/commands", params={"arm": "ur5"})
    assert r.status_code == 200, r.text
    cmd = r.json()
    hand = load_hand("utah_mit")
    T = np.array(plan["hand_pose"]["matrix"]).reshape(4, 4)
    for fc, c in zip(cmd["hand"]["fingers"], plan["contacts"], strict=True):
        K = np.array(fc["stiffness"]).reshape(3, 3)
        force = T[:3, :3].T @ np.array(c["force"])
        np.testing.assert_allclose(fc["force"], force, atol=1e-9)
        assert float(np.linalg.norm(force)) >= 1.0 - 1e-6  # at least the grip's 1 N
        np.testing.assert_allclose(
            K @ (np.subtract(fc["x_cmd"], fc["contact"])), fc["force"], atol=1e-9
        )
        f = hand.finger(fc["name"])
        q = np.array([fc["joints"][j] for j in f.joint_names])
        n_palm = T[:3, :3].T @ np.array(c["normal"])
        expected = np.array(fc["contact"]) + (f.tip_radius + 0.003) * n_palm
        assert np.linalg.norm(f.fingertip(q) - expected) < 1e-3
        np.testing.assert_allclose(T[:3, :3] @ fc["contact"] + T[:3, 3], c["position"], atol=1e-9)
    arm = load_arm("ur5")
    a = cmd["arm"]
    assert a["reachable"]
    q = np.array([a["joints"][j] for j in arm.joint_names])
    np.testing.assert_allclose(
        arm.flange_pose(q) @ DEFAULT_MOUNT,
        np.array(a["hand_pose"]["matrix"]).reshape(4, 4),
        atol=1e-6,
    )


def test_a_plan_that_cannot_hold_commands_no_force(server, fig5) -> None:
    """One finger cannot hold the cylinder: the plan's forces say so, its contact has no
    force, and the packet commands none (x_cmd is the contact: no squeeze is invented)."""
    plan = fig5.json()
    assert not plan["forces"]["holds"] and plan["contacts"][0]["force"] == [None] * 3
    cmd = httpx.get(server.url + fig5.headers["location"] + "/commands").json()
    (fc,) = cmd["hand"]["fingers"]
    assert fc["force"] is None and fc["x_cmd"] == fc["contact"]


def test_val2_program(server, fig5) -> None:
    """The example names no arm: the query asks for one (without it, no program: 409)."""
    params = {"format": "val2", "arm": "puma560"}
    r = httpx.get(server.url + fig5.headers["location"] + "/commands", params=params, timeout=60)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
    text = r.text
    assert text.startswith(".PROGRAM") and "SET grasp = TRANS(" in text and "MOVES grasp" in text


def test_figure_is_a_png(server, fig5) -> None:
    r = httpx.get(server.url + fig5.headers["location"] + "/figure.png", timeout=60)
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert r.content[:8] == b"\x89PNG\r\n\x1a\n" and len(r.content) > 10_000


def test_overlapping_figure_and_commands_requests_all_answer(server, fig5) -> None:
    """Two figure and two commands requests at once complete: the model lock is taken in
    the worker thread, never held on the event loop across an await (that deadlocked)."""
    loc = server.url + fig5.headers["location"]
    paths = ["/figure.png", "/commands", "/figure.png", "/commands?format=val2&arm=ur5"]

    def get(path: str) -> int:
        return httpx.get(loc + path, timeout=60).status_code

    with ThreadPoolExecutor(len(paths)) as ex:
        assert list(ex.map(get, paths)) == [200] * len(paths)


def test_analysis(server) -> None:
    r = httpx.post(
        server.url + "/v1/analyses",
        json=json.loads((EX / "analysis_three_points.json").read_text()),
        timeout=60,
    )
    assert r.status_code == 200, r.text
    assert r.json()["metrics"]["wrench_rank"] == 6


def test_async_job_is_polled_to_the_plan(server) -> None:
    r = httpx.post(
        server.url + "/v1/plans", json=body("fig7_thumb_index"), headers={"Prefer": "respond-async"}
    )
    assert r.status_code == 202 and r.json()["state"] in ("queued", "running", "done")
    loc = r.headers["location"]
    for _ in range(600):
        g = httpx.get(server.url + loc)
        if g.status_code == 200:
            break
        assert g.status_code == 202 and g.json()["state"] in ("queued", "running")
        time.sleep(0.1)
    assert g.status_code == 200 and g.json()["status"] == "best_effort"


def test_cancel_stops_a_running_job(server) -> None:
    doc = long_plan(5000)
    r = httpx.post(server.url + "/v1/plans", json=doc, headers={"Prefer": "respond-async"})
    loc = r.headers["location"]
    time.sleep(0.5)
    d = httpx.delete(server.url + loc)
    assert d.status_code == 200 and d.json()["state"] == "cancelled"
    g = httpx.get(server.url + loc)
    assert g.status_code == 410
    assert g.headers["content-type"].startswith("application/problem+json")


def test_problems(server) -> None:
    r = httpx.get(server.url + "/v1/plans/nope")
    assert r.status_code == 404 and r.headers["content-type"] == "application/problem+json"
    assert r.json()["status"] == 404
    bad = body("fig5_index_isotropic")
    bad["friction"] = -1
    r = httpx.post(server.url + "/v1/plans", json=bad)
    assert r.status_code == 422 and r.json()["invalid_params"][0]["name"] == "friction"
    bad = body("fig5_index_isotropic")
    bad["fingers"] = ["pinky"]
    r = httpx.post(server.url + "/v1/plans", json=bad)
    assert r.status_code == 422 and "pinky" in r.json()["detail"]
    r = httpx.get(server.url + "/v1/plans/nope/commands", params={"format": "pdf"})
    assert r.status_code == 422
    r = httpx.post(
        server.url + "/v1/plans",
        content=b"{" + b" " * 2_000_000 + b"}",
        headers={"content-type": "application/json"},
    )
    assert r.status_code == 413


def test_restart_keeps_the_plan(server, fig5, tmp_path) -> None:
    """Stop the server, start a new one on the same database: the plan is still there."""
    loc = fig5.headers["location"]
    server.stop()
    server.start()
    r = httpx.get(server.url + loc)
    assert r.status_code == 200 and r.json() == fig5.json()


def test_generated_client_plans_and_reads_commands(server, tmp_path) -> None:
    """openapi-python-client generates a client from the served schema; its methods plan a
    grasp and read its command packets; problems parse as Problem (422, 409) and the figure
    as a File (the generator is told image/png is binary)."""
    out = tmp_path / "client"
    config = tmp_path / "config.yaml"
    config.write_text("content_type_overrides:\n  image/png: application/octet-stream\n")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "openapi_python_client",
            "generate",
            "--url",
            server.url + "/openapi.json",
            "--output-path",
            str(out),
            "--meta",
            "none",
            "--config",
            str(config),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    script = f"""
import json, sys
sys.path.insert(0, {str(out.parent)!r})
from client.client import Client
from client.api.plans import create_plan, get_plan_commands, get_plan_figure, get_plan_grasp
from client.models import PlanRequest
c = Client(base_url={server.url!r}, timeout=120)
doc = json.load(open({str(EX / "fig4_two_sites.json")!r}))
req = PlanRequest.from_dict(doc)
plan = create_plan.sync(client=c, body=req)
cmds = get_plan_commands.sync_detailed(plan.id, client=c)
print(plan.status, plan.metrics.wrench_rank, cmds.status_code)
bad = create_plan.sync(client=c, body=PlanRequest.from_dict(doc | {{"friction": -1}}))
print(type(bad).__name__, bad.status, bad.invalid_params[0].name)
none = get_plan_grasp.sync(plan.id, client=c)  # no hand: no grasp
print(type(none).__name__, none.status)
png = get_plan_figure.sync(plan.id, client=c)
print(type(png).__name__, png.payload.read(8) == b"\\x89PNG\\r\\n\\x1a\\n")
"""
    res = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == [
        *["best_effort", "5", "200"],
        *["Problem", "422", "friction"],
        *["Problem", "409"],
        *["File", "True"],
    ]


def test_api_key_guards_the_routes_that_write(tmp_path, workspace_cache) -> None:
    """With GRASP_SOCIETY_API_KEY set, POST and DELETE on plans need X-API-Key; reads do not."""
    cache, params = workspace_cache
    s = Server(tmp_path / "db.sqlite3", cache, params.samples)
    s.env["GRASP_SOCIETY_API_KEY"] = "s3cret"
    s.start()
    try:
        doc = body("fig4_two_sites")
        r = httpx.post(s.url + "/v1/plans", json=doc, timeout=60)
        assert r.status_code == 401
        assert r.headers["content-type"] == "application/problem+json"
        assert (
            httpx.post(
                s.url + "/v1/plans", json=doc, headers={"X-API-Key": "wrong"}, timeout=60
            ).status_code
            == 401
        )
        ok = httpx.post(s.url + "/v1/plans", json=doc, headers={"X-API-Key": "s3cret"}, timeout=120)
        assert ok.status_code == 201
        assert httpx.get(s.url + ok.headers["location"]).status_code == 200  # reads are open
        assert httpx.delete(s.url + ok.headers["location"]).status_code == 401
    finally:
        s.stop()


def test_kill_9_during_a_job_leaves_no_job_stuck(tmp_path, workspace_cache) -> None:
    """kill -9 of the server while a job runs: after a restart the job is failed, with a
    reason, not stuck in running; the server plans again."""
    cache, params = workspace_cache
    s = Server(tmp_path / "db.sqlite3", cache, params.samples).start()
    doc = long_plan(4000)
    r = httpx.post(s.url + "/v1/plans", json=doc, headers={"Prefer": "respond-async"})
    loc = r.headers["location"]
    time.sleep(0.5)
    s.stop(kill=True)
    s.start()
    try:
        g = httpx.get(s.url + loc)
        assert g.status_code == 500 and "stopped" in g.json()["detail"]
        assert (
            httpx.post(s.url + "/v1/plans", json=body("fig4_two_sites"), timeout=120).status_code
            == 201
        )
    finally:
        s.stop()


def _ppid(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as fh:
        return int(fh.read().rsplit(")", 1)[1].split()[1])


def _workers_of(server_pid: int) -> list[int]:
    """Plan worker processes: forked by the server's forkserver (grandchildren)."""
    import os

    pids = [int(p) for p in os.listdir("/proc") if p.isdigit()]
    children = {p for p in pids if _safe(_ppid, p) == server_pid}
    return [p for p in pids if _safe(_ppid, p) in children]


def _safe(fn, pid: int) -> int:
    try:
        return int(fn(pid))
    except (OSError, ValueError, IndexError):
        return -1


def _descendants(pid: int) -> set[int]:
    """Every live process under ``pid`` (children, grandchildren, ...)."""
    import os

    parent = {p: _safe(_ppid, p) for p in (int(x) for x in os.listdir("/proc") if x.isdigit())}
    out, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, q in parent.items() if q in frontier} - out
        out |= frontier
    return out


def _busy_server(
    tmp_path: Path, workspace_cache, log: Path | None = None
) -> tuple[Server, set[int]]:
    """A server after a plan, its figure and its packets (plan workers, model processes, the
    fork server and the resource tracker all started), and the processes it started."""
    cache, params = workspace_cache
    s = Server(tmp_path / "db.sqlite3", cache, params.samples, log=log).start()
    try:
        r = httpx.post(s.url + "/v1/plans", json=body("fig4_two_sites"), timeout=120)
        assert r.status_code == 201
        plan = s.url + "/v1/plans/" + r.json()["id"]
        assert httpx.get(plan + "/figure.png", timeout=120).status_code == 200
        assert httpx.get(plan + "/commands", timeout=120).status_code == 200
        assert s.proc is not None
        started = _descendants(s.proc.pid)
        assert len(started) >= 4  # fork server, resource tracker, a worker, a model process
    except BaseException:
        s.stop()
        raise
    return s, started


def _none_left(started: set[int]) -> None:
    """Every one of the processes exits within 5 s."""
    for _ in range(100):
        left = {p for p in started if _alive(p)}
        if not left:
            break
        time.sleep(0.05)
    assert not left, f"processes left running: {sorted(left)}"


def test_kill_9_of_the_server_leaves_no_process_behind(tmp_path, workspace_cache) -> None:
    """After a plan, its figure and its packets, kill -9 of the server: every process it
    started exits within 5 s. The model processes used to stay, and the fork server with
    them (each holds the fork server's liveness pipe)."""
    import os
    import signal

    s, started = _busy_server(tmp_path, workspace_cache)
    try:
        assert s.proc is not None
        os.kill(s.proc.pid, signal.SIGKILL)
        s.proc.wait(timeout=30)
        s.proc = None
        _none_left(started)
    finally:
        s.stop()


def test_a_stopped_server_releases_what_it_started(tmp_path, workspace_cache) -> None:
    """After a plan, its figure and its packets, SIGTERM: the server exits (0, or by the
    signal uvicorn re-raises), every process it started is gone within 5 s, and its log has
    no traceback and no leaked semaphores (the model pool's queues, released only when its
    processes are joined: "5 leaked semaphore objects" until 2026-12-22)."""
    log = tmp_path / "server.log"
    s, started = _busy_server(tmp_path, workspace_cache, log)
    try:
        assert s.proc is not None
        proc, s.proc = s.proc, None
        proc.terminate()
        # uvicorn stops gracefully on SIGTERM, then raises the signal again as it exits
        assert proc.wait(timeout=60) in (0, -15)
    finally:
        s.stop()
    _none_left(started)
    text = log.read_text()
    assert "serving on" in text  # the log is the server's
    assert "leaked" not in text and "Traceback" not in text, text


def _alive(pid: int) -> bool:
    """Whether the process runs (not gone, not a zombie waiting for its parent)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_dying_worker_fails_its_job_and_the_pool_survives(tmp_path, workspace_cache) -> None:
    import os
    import signal

    cache, params = workspace_cache
    s = Server(tmp_path / "db.sqlite3", cache, params.samples).start()
    try:
        doc = long_plan(3000)
        r = httpx.post(s.url + "/v1/plans", json=doc, headers={"Prefer": "respond-async"})
        loc = r.headers["location"]
        assert s.proc is not None
        for _ in range(2400):  # the job runs once its hand's workspace models are built
            if httpx.get(s.url + loc).json().get("state") == "running":
                break
            time.sleep(0.05)
        # Every worker process the server has (warm plan workers, model processes): the one
        # planning this job among them.
        workers = _workers_of(s.proc.pid)
        assert workers, "no worker process found"
        for pid in workers:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        for _ in range(100):
            g = httpx.get(s.url + loc)
            if g.status_code != 202:
                break
            time.sleep(0.05)
        assert g.status_code == 500 and "died" in g.json()["detail"]
        assert (
            httpx.post(s.url + "/v1/plans", json=body("fig4_two_sites"), timeout=120).status_code
            == 201
        )
    finally:
        s.stop()


UTAH_URDF = (
    Path(__file__).resolve().parent.parent / "robot_models" / "urdf" / "utah_mit_hand.urdf"
).read_text()
UPLOAD_SPEC = {
    "name": "my_utah",
    "palm_frame": "palm",
    "fingers": {"index": {"tip_frame": "index_tip", "tip_radius": 0.0095}},
}


def _upload(server, urdf: str, spec: dict | str, **kw) -> httpx.Response:
    text = spec if isinstance(spec, str) else json.dumps(spec)
    return httpx.post(
        server.url + "/v1/models/hands",
        files={"urdf": ("h.urdf", urdf)},
        data={"spec": text},
        timeout=60,
        **kw,
    )


def test_uploaded_hand_plans_by_name(server) -> None:
    r = _upload(server, UTAH_URDF, UPLOAD_SPEC)
    assert r.status_code == 201, r.text
    assert r.json()["fingers"][0]["name"] == "index"
    assert _upload(server, UTAH_URDF, UPLOAD_SPEC).status_code == 409  # the name is taken
    doc = body("fig5_index_isotropic")
    doc["hand"] = "my_utah"
    p = httpx.post(server.url + "/v1/plans", json=doc, timeout=120)
    assert p.status_code == 201, p.text
    assert p.json()["status"] == "best_effort"


EVIL = {
    "xxe": """<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY s SYSTEM "file:///etc/passwd">]>
<robot name="x"><link name="palm"/><link name="a&s;"/></robot>""",
    "laughs": """<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">
<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>
<robot name="x"><link name="&c;"/></robot>""",
    "traversal": UTAH_URDF.replace(
        '<sphere radius="0.0095"/>', '<mesh filename="../../../etc/passwd"/>', 1
    ),
    "mesh": UTAH_URDF.replace('<sphere radius="0.0095"/>', '<mesh filename="meshes/tip.stl"/>', 1),
    "absolute": UTAH_URDF.replace('<sphere radius="0.0095"/>', '<mesh filename="/etc/passwd"/>', 1),
}


@pytest.mark.parametrize("case", list(EVIL))
def test_hostile_uploads_are_refused(server, case: str) -> None:
    spec = dict(UPLOAD_SPEC, name=f"evil_{case}")
    r = _upload(server, EVIL[case], spec)
    assert r.status_code == 422, r.text
    assert r.headers["content-type"] == "application/problem+json"
    assert "root:" not in r.text  # nothing of /etc/passwd comes back
    assert httpx.get(server.url + f"/v1/models/hands/evil_{case}").status_code == 404


@pytest.mark.parametrize(
    "spec,status",
    [
        (
            dict(
                UPLOAD_SPEC,
                name="bad_frame",
                fingers={"index": {"tip_frame": "nope", "tip_radius": 0.01}},
            ),
            422,
        ),
        ("{not json", 422),
        (dict(UPLOAD_SPEC, name="../x"), 422),
        (dict(UPLOAD_SPEC, name="utah_mit"), 409),
    ],
)
def test_bad_specs_are_refused(server, spec, status: int) -> None:
    assert _upload(server, UTAH_URDF, spec).status_code == status


def test_oversized_upload_is_413(server) -> None:
    big = UTAH_URDF + "<!--" + "x" * 2_100_000 + "-->"
    assert _upload(server, big, dict(UPLOAD_SPEC, name="big")).status_code == 413


def test_unknown_solver_is_a_problem(server) -> None:
    doc = body("fig4_two_sites")
    doc["options"] = {"solver": "gurobi9000"}
    r = httpx.post(server.url + "/v1/plans", json=doc)
    assert r.status_code == 422 and "installed" in r.json()["detail"]
    a = json.loads((EX / "analysis_three_points.json").read_text())
    a["options"] = {"solver": "nope"}
    assert httpx.post(server.url + "/v1/analyses", json=a).status_code == 422

"""Hostile input against a real server on loopback (issue 12, items 2, 3 and 7): every bad
input is refused the same way on every route, as a problem+json without internal class
names and never a 5xx; uploads are bounded before any model is built and built off the
event loop; one name rule for every name."""

from __future__ import annotations

import copy
import json
import re
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from robot_models.hand_limits import HandLimits
from robot_models.spec import NAME_PATTERN as SPEC_NAME_PATTERN
from schemas.common import NAME_PATTERN
from service.examples import examples_dir
from service.limits import UploadLimits
from tests.helpers import no_client_gc
from tests.server import Server

EX = examples_dir()
QUOTA = 5  # uploaded hands this module's server takes (GRASP_SOCIETY_MAX_UPLOADED_HANDS)
# What no client may see: exception classes, module paths, tracebacks.
INTERNAL = re.compile(r"\w+(Error|Exception)\b|Traceback|pydantic_core|robot_models\.|solvers\.")


@pytest.fixture(scope="module")
def server(tmp_path_factory, workspace_cache):
    cache, params = workspace_cache
    d = tmp_path_factory.mktemp("hostile")
    s = Server(d / "plans.sqlite3", cache, params.samples)
    s.env["GRASP_SOCIETY_MAX_UPLOADED_HANDS"] = str(QUOTA)
    s.env["GRASP_SOCIETY_UPLOADS_DIR"] = str(d / "uploads")
    s.start()
    s.uploads = d / "uploads"  # type: ignore[attr-defined]
    yield s
    s.stop()


def rss_mb(pid: int) -> float:
    """Resident memory of a process [MB] (VmRSS)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def refused(r: httpx.Response, status: int = 422) -> dict:
    """The response is the problem expected, and tells nothing of the server's insides."""
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/problem+json"
    assert not INTERNAL.search(r.text), r.text
    return r.json()


# --- one validation path ----------------------------------------------------------------------


def _doc(name: str) -> dict:
    return json.loads((EX / f"{name}.json").read_text())


POSE = {"position": [0.5, 0.0, 0.3], "quaternion": [0, 0, 0, 1]}
BAD_OBJECTS = {
    "non-unit quaternion": {
        "type": "sphere",
        "radius": 0.03,
        "pose": {**POSE, "quaternion": [0, 0, 0, 2]},
    },
    "zero quaternion": {
        "type": "sphere",
        "radius": 0.03,
        "pose": {**POSE, "quaternion": [0, 0, 0, 0]},
    },
    "ellipsoid axis < 0": {"type": "ellipsoid", "semi_axes": [0.05, -1, 0.05], "pose": POSE},
    "ellipsoid axes 1e-300": {"type": "ellipsoid", "semi_axes": [1e-300] * 3, "pose": POSE},
    "box size 0": {
        "type": "box",
        "half_extents": [0.05, 0, 0.05],
        "edge_radius": 0.001,
        "pose": POSE,
    },
    "edge radius > box": {
        "type": "box",
        "half_extents": [0.05] * 3,
        "edge_radius": 0.1,
        "pose": POSE,
    },
    "radius 5e-324": {"type": "sphere", "radius": 5e-324, "pose": POSE},
    "radius 1e300": {"type": "sphere", "radius": 1e300, "pose": POSE},
    "position 1e300": {
        "type": "sphere",
        "radius": 0.03,
        "pose": {**POSE, "position": [1e300, 0, 0]},
    },
}
BAD_FIELDS = {  # (path in both requests, value)
    "all-zero task": (["task"], {"stability": [0] * 6, "anticipated": [0] * 6}),
    "task 1e300": (["task", "anticipated"], [1e300] * 6),
    "gravity 1e300": (["gravity"], [0, 0, -1e300]),
    "torque scale 5e-324": (["task", "torque_scale"], 5e-324),
}


def _set(doc: dict, path: list[str], value: object) -> dict:
    out = copy.deepcopy(doc)
    cur = out
    for k in path[:-1]:
        cur = cur.setdefault(k, {})
    cur[path[-1]] = value
    return out


def _cases() -> list[tuple[str, str, dict]]:
    plan = _doc("fig5_index_isotropic")
    by_hand, by_point = _doc("analysis_utah_hand"), _doc("analysis_three_points")
    out = []
    for label, obj in BAD_OBJECTS.items():
        for route, doc in (
            ("/v1/plans", plan),
            ("/v1/analyses", by_hand),
            ("/v1/analyses", by_point),
        ):
            out.append((label, route, _set(doc, ["object"], obj)))
    for label, (path, value) in BAD_FIELDS.items():
        for route, doc in (
            ("/v1/plans", plan),
            ("/v1/analyses", by_hand),
            ("/v1/analyses", by_point),
        ):
            out.append((label, route, _set(doc, path, value)))
    bad_poses = {
        "non-unit hand pose": {**POSE, "quaternion": [0, 0, 0, 3]},
        "hand pose 1e300": {**POSE, "position": [1e300, 0, 0]},
    }
    for label, pose in bad_poses.items():
        out.append((label, "/v1/plans", _set(plan, ["initial", "hand_pose"], pose)))
        out.append((label, "/v1/analyses", _set(by_hand, ["hand_pose"], pose)))
    out.append(
        ("joint 1e300", "/v1/analyses", _set(by_hand, ["joints"], {"index_proximal": 1e300}))
    )
    out.append(("force limit 1e300", "/v1/plans", _set(plan, ["options", "force_limit"], 1e300)))
    out.append(("force limit 1e300", "/v1/analyses", _set(by_point, ["force_limit"], 1e300)))
    return out


def test_every_route_refuses_the_same_bad_input_the_same_way(server) -> None:
    """Plans and analyses: each bad input a 422 'Invalid request' naming the same field,
    from the schema (so before any worker), without internal class names."""
    seen: dict[str, set[str]] = {}
    for label, route, doc in _cases():
        p = refused(httpx.post(server.url + route, json=doc, timeout=30))
        assert p["type"] == "/problems/invalid-request", (label, route, p)
        field = p["invalid_params"][0]["name"]
        seen.setdefault(label, set()).add(field.removeprefix("initial.").removeprefix("options."))
    for label, fields in seen.items():
        assert len(fields) == 1, (label, fields)  # the same field on every route


def test_a_plan_the_worker_refuses_names_no_internal_class() -> None:
    """A refusal only the planner can make (here a finger the hand lacks, sent past the
    route's check) crosses back in words, without the exception's class."""
    import multiprocessing as mp

    from service.errors import FailureKind
    from service.worker import plan_worker

    doc = _doc("fig5_index_isotropic") | {"fingers": ["pinky"]}
    parent, child = mp.Pipe(duplex=False)
    plan_worker(child, "id", json.dumps(doc), "/nonexistent", 2**8, 0.00635)
    reply = parent.recv()
    assert reply.kind is FailureKind.INVALID_REQUEST and "pinky" in reply.detail
    assert not INTERNAL.search(reply.detail), reply.detail


# --- names ------------------------------------------------------------------------------------


def test_one_name_rule_for_the_schemas_and_the_specs() -> None:
    """The wire's Name and the spec files' names are one pattern."""
    assert NAME_PATTERN == SPEC_NAME_PATTERN


BAD_NAMES = [
    "utah_mit\n",
    "../../../../tmp/pwn",
    "a\x00b",
    "",
    "x" * 5000,
    "1abc",
    "a b",
    "\uff55\uff54\uff41\uff48",  # full-width 'utah'
    "e\u0301",
]


def test_bad_names_are_refused_everywhere(server) -> None:
    """A name breaking the rule is a 422 as a hand, arm, finger or solver of a plan, a finger
    of an analysis, and a spec or finger name of an upload; nothing is written."""
    plan, an = _doc("fig5_index_isotropic"), _doc("analysis_utah_hand")
    for name in BAD_NAMES:
        for doc in (
            _set(plan, ["hand"], name),
            _set(plan, ["arm"], name),
            _set(plan, ["fingers"], [name]),
            _set(plan, ["options", "solver"], name),
        ):
            refused(httpx.post(server.url + "/v1/plans", json=doc, timeout=30))
        doc = _set(an, ["contacts"], [{"finger": name}])
        refused(httpx.post(server.url + "/v1/analyses", json=doc, timeout=30))
        refused(upload(server, hand_urdf(1, 4), spec(name, 1)))
        fingers = {name: {"tip_frame": "f0_tip", "tip_radius": 0.009}}
        refused(upload(server, hand_urdf(1, 4), {**spec("ok_name", 1), "fingers": fingers}))
    assert not any(server.uploads.glob("*utah*"))
    hands = [h["name"] for h in httpx.get(server.url + "/v1/models/hands").json()]
    assert hands == ["allegro", "utah_mit"]


# --- uploads ----------------------------------------------------------------------------------


def hand_urdf(
    fingers: int,
    joints: int,
    *,
    axis: str = "0 1 0",
    limits: tuple[str, str] | None = ("0", "1.5"),
    kind: str = "revolute",
    origin: str = "0 0 0.03",
    shapes: int = 1,
    fixed_links: int = 0,
) -> str:
    """A palm and ``fingers`` serial fingers of ``joints`` joints each (the first abducts
    when there are three or more), fingertip spheres at frames f<i>_tip."""
    out = [
        '<?xml version="1.0"?>',
        '<robot name="gen">',
        '<link name="palm"><collision><origin xyz="-0.015 0 0"/>'
        '<geometry><box size="0.03 0.09 0.1"/></geometry></collision></link>',
    ]
    shape = (
        '<collision><origin xyz="0 0 0.015"/>'
        '<geometry><cylinder radius="0.008" length="0.03"/></geometry></collision>'
    )
    for k in range(fixed_links):
        out.append(
            f'<joint name="x{k}" type="fixed"><parent link="palm"/><child link="x{k}"/></joint>'
            f'<link name="x{k}"/>'
        )
    for f in range(fingers):
        parent = "palm"
        for j in range(joints):
            ax = "1 0 0" if (j == 0 and joints >= 3) else axis
            xyz = f"0 {0.02 * f:.3f} 0.05" if j == 0 else origin
            lim = (
                ""
                if limits is None
                else f'<limit lower="{limits[0]}" upper="{limits[1]}" effort="5" velocity="6"/>'
            )
            out.append(
                f'<joint name="f{f}_j{j}" type="{kind}"><parent link="{parent}"/>'
                f'<child link="f{f}_l{j}"/><origin xyz="{xyz}"/><axis xyz="{ax}"/>{lim}</joint>'
                f'<link name="f{f}_l{j}">{shape * shapes}</link>'
            )
            parent = f"f{f}_l{j}"
        out.append(
            f'<joint name="f{f}_tipj" type="fixed"><parent link="{parent}"/>'
            f'<child link="f{f}_tip"/><origin xyz="0 0 0.03"/></joint>'
            f'<link name="f{f}_tip"><collision><geometry><sphere radius="0.009"/></geometry>'
            "</collision></link>"
        )
    out.append("</robot>")
    return "\n".join(out)


def spec(name: str, fingers: int) -> dict:
    return {
        "name": name,
        "palm_frame": "palm",
        "fingers": {
            f"f{i}": {"tip_frame": f"f{i}_tip", "tip_radius": 0.009} for i in range(fingers)
        },
    }


def upload(server, urdf: str, spec_doc: dict | str) -> httpx.Response:
    text = spec_doc if isinstance(spec_doc, str) else json.dumps(spec_doc)
    return httpx.post(
        server.url + "/v1/models/hands",
        files={"urdf": ("h.urdf", urdf)},
        data={"spec": text},
        timeout=120,
    )


def _stall_probe(server, stop: threading.Event, times: list[float]) -> None:
    """/healthz answer times [s] (one kept-alive connection) until ``stop`` is set: an
    event-loop stall shows as one long answer."""
    with httpx.Client(timeout=30) as client:
        while not stop.is_set():
            t = time.perf_counter()
            client.get(server.url + "/healthz")
            times.append(time.perf_counter() - t)
            time.sleep(0.005)


HUGE = {  # the uploads, and each limit passed by one
    "300-joint finger": (hand_urdf(1, 300), spec("huge_a", 1), "movable_joints"),
    "100 one-joint fingers": (hand_urdf(100, 1), spec("huge_b", 8), "movable_joints"),
    "9 fingers": (hand_urdf(9, 1), spec("huge_c", 9), "fingers"),
    "9 joints on a finger": (hand_urdf(1, 9), spec("huge_d", 1), "joints_per_finger"),
    "65 links": (hand_urdf(1, 4, fixed_links=59), spec("huge_f", 1), "links"),
    "65 collision shapes": (hand_urdf(2, 4, shapes=8), spec("huge_e", 2), "collision_shapes"),
}


def test_uploads_beyond_the_limits_are_refused_before_building(server) -> None:
    """Each a 422 naming its limit, within 2 s, with the event loop free (healthz within
    0.5 s throughout: the 300-joint finger froze the server 3-6 s; a generous bound, as the
    suite's machine is shared) and under 50 MB of server memory each."""
    pid = server.proc.pid
    for label, (urdf, spec_doc, limit) in HUGE.items():
        before = rss_mb(pid)
        stop, worst = threading.Event(), []
        with no_client_gc():
            probe = threading.Thread(target=_stall_probe, args=(server, stop, worst))
            probe.start()
            while not worst:  # the probe is answering before the upload starts
                time.sleep(0.001)
            t = time.perf_counter()
            r = upload(server, urdf, spec_doc)
            took = time.perf_counter() - t
            stop.set()
            probe.join()
        p = refused(r)
        assert f"'{limit}'" in p["detail"], (label, p)
        assert took < 2.0, (label, took)
        assert max(worst) < 0.5, (label, max(worst))
        assert rss_mb(pid) - before < 50, label
    assert list(server.uploads.glob("*.json")) == []


BAD_KINEMATICS = {
    "zero joint axis": (hand_urdf(1, 4, axis="0 0 0"), "axis"),
    "equal limits": (hand_urdf(1, 4, limits=("0.5", "0.5")), "cannot move"),
    "inverted limits": (hand_urdf(1, 4, limits=("1", "0")), "cannot move"),
    "unlimited prismatic": (
        hand_urdf(1, 2, kind="prismatic", limits=("-1e300", "1e300")),
        "limits",
    ),
    "prismatic without limits": (hand_urdf(1, 2, kind="prismatic", limits=None), "Pinocchio"),
    "continuous joint": (hand_urdf(1, 4, kind="continuous", limits=None), "continuous"),
    "origin 1e300": (hand_urdf(1, 4, origin="0 0 1e300"), "extent"),
    "NaN origin": (hand_urdf(1, 4, origin="0 0 nan"), "finite"),
}


def test_bad_kinematics_are_refused_at_upload(server) -> None:
    """Kinematics the planner cannot use are a 422 saying what is wrong, never stored."""
    for i, (label, (urdf, words)) in enumerate(BAD_KINEMATICS.items()):
        p = refused(upload(server, urdf, spec(f"kin_{i}", 1)))
        assert words in p["detail"], (label, p)
    assert list(server.uploads.glob("*.json")) == []


def test_short_fingers_plan_and_uploads_are_deleted(server) -> None:
    """Hands of 2 and 3 joints per finger upload, plan and analyse without a 5xx; DELETE
    removes an uploaded hand (204, then 404), refuses a bundled one (409)."""
    for joints in (2, 3):
        name = f"short_{joints}"
        r = upload(server, hand_urdf(2, joints), spec(name, 2))
        assert r.status_code == 201, r.text
        assert [len(f["joints"]) for f in r.json()["fingers"]] == [joints, joints]
        doc = _doc("fig5_index_isotropic")
        doc |= {"hand": name, "fingers": ["f0", "f1"], "options": {"max_iterations": 20}}
        doc["object"] = {"type": "sphere", "radius": 0.02, "pose": POSE}
        p = httpx.post(server.url + "/v1/plans", json=doc, timeout=120)
        assert p.status_code == 201, p.text
        a = _doc("analysis_utah_hand") | {
            "hand": name,
            "contacts": [{"finger": "f0"}, {"finger": "f1"}],
        }
        assert httpx.post(server.url + "/v1/analyses", json=a, timeout=60).status_code == 200
        d = httpx.delete(server.url + f"/v1/models/hands/{name}")
        assert d.status_code == 204, d.text
        refused(httpx.get(server.url + f"/v1/models/hands/{name}"), 404)
        refused(httpx.delete(server.url + f"/v1/models/hands/{name}"), 404)
    refused(httpx.delete(server.url + "/v1/models/hands/utah_mit"), 409)
    assert httpx.get(server.url + "/v1/models/hands/utah_mit").status_code == 200


def test_the_spec_nested_5000_deep_and_an_oversized_urdf(server) -> None:
    """A spec nested 5000 deep is a 422 (not a RecursionError); a URDF over the upload limit
    but under the body limit is a 413 naming the limit."""
    deep = '{"name": "deep", "palm_frame": "palm", "fingers": ' + "[" * 5000 + "]" * 5000 + "}"
    refused(upload(server, hand_urdf(1, 4), deep))
    limit = UploadLimits().urdf_bytes
    big = hand_urdf(1, 4) + "<!--" + "x" * limit + "-->"
    p = refused(upload(server, big, spec("big", 1)), 413)
    assert str(limit) in p["detail"]


def test_the_upload_quota(server) -> None:
    """Past QUOTA uploaded hands, a 409 until one is deleted; a name taken ignoring case is
    a 409 too."""
    names = [f"quota_{i}" for i in range(QUOTA)]
    for name in names:
        assert upload(server, hand_urdf(1, 4), spec(name, 1)).status_code == 201
    refused(upload(server, hand_urdf(1, 4), spec("Quota_0", 1)), 409)
    p = refused(upload(server, hand_urdf(1, 4), spec("one_more", 1)), 409)
    assert p["type"] == "/problems/upload-quota"
    assert httpx.delete(server.url + f"/v1/models/hands/{names[0]}").status_code == 204
    assert upload(server, hand_urdf(1, 4), spec("one_more", 1)).status_code == 201
    for name in [*names[1:], "one_more"]:
        assert httpx.delete(server.url + f"/v1/models/hands/{name}").status_code == 204


BUILD_UNDER_1_MIB = """
import asyncio, json
from service.limits import UploadLimits
from service.problems import ProblemError
from service.uploads import build
from tests.test_hostile_inputs import hand_urdf, spec

mapping = {**spec("tight", 1), "kind": "hand", "urdf": "tight.urdf"}
try:
    asyncio.run(build(hand_urdf(1, 4), mapping, UploadLimits(build_memory_bytes=2**20)))
    print(json.dumps({"raised": False}))
except ProblemError as exc:
    print(json.dumps({"raised": True, "status": exc.status, "detail": str(exc.detail)}))
"""


def test_a_build_over_its_memory_limit_is_refused() -> None:
    """The build worker's memory limit holds: a budget of 1 MiB cannot build a hand. In a
    fresh interpreter, as in a server: a fork server that other tests have started in this
    process with the planner preloaded would let a tiny build fit in memory it already has."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    out = subprocess.run(
        [sys.executable, "-c", BUILD_UNDER_1_MIB],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["raised"] and got["status"] == 422 and "MiB" in got["detail"]


def test_the_limits_fit_the_wire() -> None:
    """The hand limits are below the wire's caps (a finger per contact, a joint per name)."""
    from schemas.common import MAX_CONTACTS, MAX_JOINTS

    h = HandLimits()
    assert h.fingers <= MAX_CONTACTS and h.movable_joints <= MAX_JOINTS


def test_json_a_parser_would_take_half_or_not_at_all_is_a_problem_that_says_where(
    server,
) -> None:
    """Over HTTP (service/json_bodies.py): a plan request with a key given twice (the
    parser would plan one of the two masses), nested 5000 deep, or with a 5000-digit
    integer is a 422 problem naming the line and column of the fault; before, the first
    was planned and the others were a bare 400."""
    from service.problems import json_position

    doc = (EX / "fig7_four_fingers.json").read_text()
    twice = doc.replace('"type":', '"mass": 9.0, "mass": 0.1, "type":', 1)
    deep = '{"hand": "utah_mit", "fingers": ' + "[" * 5000 + "]" * 5000 + "}"
    long = '{"hand": "utah_mit", "fingers": [' + "7" * 5000 + "]}"
    headers = {"content-type": "application/json"}
    for body, at, words in [
        (twice, twice.index('{"mass"'), "the key 'mass' is given twice in one object"),
        (deep, deep.index("[") + 4999, "nested too deep (5001 levels)"),
        (long, long.index("7"), f"an integer of more than {sys.get_int_max_str_digits()} digits"),
    ]:
        r = httpx.post(server.url + "/v1/plans", content=body, headers=headers, timeout=60)
        p = refused(r)
        line, column = json_position(body, at)
        assert p["detail"] == f"body: invalid JSON at line {line}, column {column}: {words}", p

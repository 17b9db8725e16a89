"""A hostile client against a real server on loopback (issue 12): the figures of
docs/reliability.md.

(a) a battery of distinct bad inputs on every route: responses by status code, 5xx other
than the documented 503/504, error bodies that are not problem+json or that leak internal
names; (b) the longest /healthz answer (a probe every ~10 ms) while the worst requests run;
(c) the server's memory growth per rejected upload; (d) jobs lost across a kill -9 of the
server; (e) 8 identical sync POSTs at once, and a full queue (503 + Retry-After).

    python benchmarks/hostile.py [--quick] [--cache DIR] [--json OUT]

Exit status 1 if any undocumented 5xx, non-problem error body or leak was seen.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the repo root: tests/
from service.limits import UploadLimits
from tests.server import Server
from tests.test_hostile_inputs import (
    BAD_KINEMATICS,
    BAD_NAMES,
    HUGE,
    _cases,
    _doc,
    _set,
    hand_urdf,
    spec,
)
from tests.test_hostile_load import long_plan

PROBLEM = "application/problem+json"
LEAK = re.compile(r"robot_models\.|solvers\.|pydantic_core|Traceback")
CLASS_NAME = re.compile(r"\b\w+(Error|Exception)\b")
DOCUMENTED_5XX = {503, 504}
ASYNC = {"Prefer": "respond-async"}
QUIET = ["--log-level", "warning"]
URDF_LIMIT = UploadLimits().urdf_bytes  # a URDF over it, under the body limit: 413


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


class PatientServer(Server):
    """tests.server.Server with 5 minutes to start (its 60 s are short on a loaded machine:
    the imports alone took 20 s here)."""

    def start(self) -> PatientServer:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "serve", "--port", str(self.port), *QUIET],
            env=self.env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        end = time.monotonic() + 300
        while time.monotonic() < end:
            try:
                if httpx.get(self.url + "/healthz", timeout=5).status_code == 200:
                    return self
            except httpx.HTTPError:
                time.sleep(0.2)
            if self.proc.poll() is not None:
                break
        self.stop()
        raise RuntimeError("the server did not start")


def start(tmp: Path, cache: Path, samples: int, **env: object) -> Server:
    s = PatientServer(tmp / "db.sqlite3", cache, samples)
    s.env["GRASP_SOCIETY_UPLOADS_DIR"] = str(tmp / "uploads")
    s.env.update({f"GRASP_SOCIETY_{k.upper()}": str(v) for k, v in env.items()})
    s.start()
    end = time.monotonic() + 900
    while httpx.get(s.url + "/healthz", timeout=30).json()["status"] == "warming":
        if time.monotonic() > end:
            raise RuntimeError("the warm-up did not end")
        time.sleep(0.2)
    return s


# --- (a) the battery --------------------------------------------------------------------------


class Battery:
    """Sends each input once and keeps what came back."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.client = httpx.Client(base_url=url, timeout=180)
        self.codes: Counter[int] = Counter()
        self.tried = 0
        self.bad: list[tuple[str, str, int, str]] = []  # (label, request, status, why + body)
        self.class_names: list[tuple[str, str]] = []
        self.accepted: list[str] = []  # inputs answered 2xx (valid, or harmless junk)

    def check(self, label: str, request: str, r: httpx.Response) -> None:
        self.tried += 1
        self.codes[r.status_code] += 1
        text = r.text[:400]
        why = []
        if r.status_code >= 500 and r.status_code not in DOCUMENTED_5XX:
            why.append("undocumented 5xx")
        if r.status_code >= 400:
            if r.headers.get("content-type") != PROBLEM:
                why.append(f"not problem+json ({r.headers.get('content-type')})")
            if LEAK.search(r.text):
                why.append("leak")
            if CLASS_NAME.search(r.text):
                self.class_names.append((label, text))
        if why:
            self.bad.append((label, request, r.status_code, "; ".join(why) + ": " + text))

    def send(self, label: str, method: str, path: str, **kw: object) -> httpx.Response | None:
        try:
            r = self.client.request(method, path, **kw)  # type: ignore[arg-type]
        except httpx.HTTPError as exc:  # a dropped connection counts as a failure
            self.tried += 1
            self.codes[0] += 1
            self.bad.append((label, f"{method} {path}", 0, f"no response: {exc!r}"))
            return None
        self.check(label, f"{method} {path}", r)
        if r.status_code < 300:
            self.accepted.append(f"{label} -> {r.status_code}")
        return r

    def raw(self, label: str, method: str, path: str, body: bytes, ctype: str) -> None:
        self.send(label, method, path, content=body, headers={"content-type": ctype})

    def upload(self, label: str, urdf: str, spec_doc: dict | str) -> None:
        text = spec_doc if isinstance(spec_doc, str) else json.dumps(spec_doc)
        r = self.send(
            label,
            "POST",
            "/v1/models/hands",
            files={"urdf": ("h.urdf", urdf)},
            data={"spec": text},
        )
        if r is not None and r.status_code == 201:  # not a refusal: note it and clean up
            self.bad.append((label, "POST /v1/models/hands", 201, "accepted: " + r.text[:200]))
            self.client.delete(f"/v1/models/hands/{r.json()['name']}")


def lying_content_length(url: str) -> tuple[int, str]:
    """A body of 2 MB sent under 'Content-Length: 100': the server must not trust it."""
    host, port = url.removeprefix("http://").split(":")
    body = json.dumps({"pad": "x" * 2_000_000}).encode()
    head = (
        f"POST /v1/plans HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
        "Content-Length: 100\r\nConnection: close\r\n\r\n"
    ).encode()
    with socket.create_connection((host, int(port)), timeout=30) as s:
        s.sendall(head + body[:100])
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    status = int(data.split(b" ", 2)[1])
    return status, data.decode("latin-1")


def battery(url: str) -> Battery:
    b = Battery(url)
    plan, by_hand, by_point = (
        _doc("fig5_index_isotropic"),
        _doc("analysis_utah_hand"),
        _doc("analysis_three_points"),
    )
    # Items 3 and 7 of the issue: the same bad values on plans and analyses.
    for label, route, doc in _cases():
        b.send(label, "POST", route, json=doc)
    for name in BAD_NAMES:
        short = repr(name[:20])
        for field, doc in (
            ("hand", _set(plan, ["hand"], name)),
            ("arm", _set(plan, ["arm"], name)),
            ("fingers", _set(plan, ["fingers"], [name])),
            ("solver", _set(plan, ["options", "solver"], name)),
        ):
            b.send(f"name {short} as {field}", "POST", "/v1/plans", json=doc)
        doc = _set(by_hand, ["contacts"], [{"finger": name}])
        b.send(f"name {short} as analysis finger", "POST", "/v1/analyses", json=doc)
        b.upload(f"name {short} as spec name", hand_urdf(1, 4), spec(name, 1))
        fingers = {name: {"tip_frame": "f0_tip", "tip_radius": 0.009}}
        b.upload(
            f"name {short} as spec finger",
            hand_urdf(1, 4),
            {**spec("ok_name", 1), "fingers": fingers},
        )
    # JSON the parser sees first: NaN/Infinity tokens, deep nesting, wrong types, junk.
    base = json.dumps(plan)
    tokens = {
        "NaN friction": base.replace('"friction": 0.5', '"friction": NaN'),
        "Infinity radius": json.dumps(_set(plan, ["object", "radius"], 0.654321)).replace(
            "0.654321", "Infinity"
        ),
        "-Infinity position": json.dumps(
            _set(plan, ["object", "pose", "position"], [0.123456, 0, 0.3])
        ).replace("0.123456", "-Infinity"),
    }
    for route, doc in (("/v1/plans", plan), ("/v1/analyses", by_point)):
        for label, text in tokens.items():
            b.raw(label, "POST", route, text.encode(), "application/json")
        for label, text in {
            "deep JSON object 5000": '{"a":' * 5000 + "1" + "}" * 5000,
            "deep JSON array 5000": "[" * 5000 + "]" * 5000,
            "deep JSON in a field": json.dumps(doc)[:-1]
            + ', "x": '
            + "[" * 5000
            + "]" * 5000
            + "}",
            "truncated JSON": json.dumps(doc)[:-7],
            "empty body": "",
            "top-level array": "[1, 2, 3]",
            "top-level string": '"plan"',
            "null": "null",
            "invalid UTF-8": "\udcff",
            "BOM": "\ufeff" + json.dumps(doc),
        }.items():
            body = text.encode("utf-8", "surrogateescape")
            b.raw(label, "POST", route, body, "application/json")
        b.raw(
            "form instead of JSON", "POST", route, b"a=1&b=2", "application/x-www-form-urlencoded"
        )
        b.raw("XML instead of JSON", "POST", route, b"<plan/>", "application/xml")
        b.raw(
            "huge body 2 MB",
            "POST",
            route,
            json.dumps({"pad": "x" * 2_000_000}).encode(),
            "application/json",
        )
        b.send(
            "huge chunked body 2 MB",
            "POST",
            route,
            content=iter([b'{"pad": "', b"x" * 2_000_000, b'"}']),
            headers={"content-type": "application/json"},
        )
        b.send("unknown field 900 KB", "POST", route, json=doc | {"pad": "x" * 900_000})
        b.send("wrong types", "POST", route, json={k: [] for k in doc})
        b.send(
            "10000 contacts", "POST", route, json=doc | {"contacts": [{"finger": "index"}] * 10_000}
        )
        b.send("friction -1", "POST", route, json=doc | {"friction": -1})
        b.send(
            "friction 1e309 (inf)",
            "POST",
            route,
            content=base.replace('"friction": 0.5', '"friction": 1e309').encode(),
            headers={"content-type": "application/json"},
        )
    status, text = lying_content_length(url)
    b.tried += 1
    b.codes[status] += 1
    if status >= 500 and status not in DOCUMENTED_5XX:
        b.bad.append(("Content-Length: 100 with 2 MB", "POST /v1/plans", status, text[:400]))
    b.send("Prefer junk", "POST", "/v1/plans", json=plan, headers={"prefer": "x" * 8000})
    # Ids and query strings on the GET (and DELETE) routes.
    made = b.client.post("/v1/plans", json=plan)
    pid = made.json()["id"] if made.status_code == 201 else "0" * 64
    ids = [
        "' OR 1=1 --",
        "1; DROP TABLE plans; --",
        '" UNION SELECT * FROM jobs --',
        "%00",
        "..%2F..%2Fetc%2Fpasswd",
        "x" * 5000,
        "\u202e",
        "0" * 64,
        pid.upper(),
        "-1",
    ]
    for i in ids:
        for tail in ("", "/figure.png", "/commands", "/commands?format=val2"):
            b.send(f"id {i[:20]!r}{tail}", "GET", f"/v1/plans/{i}{tail}")
        b.send(f"DELETE id {i[:20]!r}", "DELETE", f"/v1/plans/{i}")
        b.send(f"hand {i[:20]!r}", "GET", f"/v1/models/hands/{i}")
        b.send(f"DELETE hand {i[:20]!r}", "DELETE", f"/v1/models/hands/{i}")
    for q in (
        "format=pdf",
        "format=val2&arm=" + "x" * 100,
        "arm=' OR 1=1 --",
        "arm=ur5%00",
        "arm=../../etc/passwd",
        "arm=nosuch",
        "format=val2",
        "format=val2&arm=ur5&format=json",
    ):
        b.send(f"commands ?{q[:30]}", "GET", f"/v1/plans/{pid}/commands?{q}")
    for path in ("/v1/plans", "/v1/models/hands", "/v1/models/arms", "/v1/solvers", "/healthz"):
        b.send(f"{path} with junk query", "GET", path + "?limit=-1&x=" + "%00" * 100)
    b.send("method not allowed", "PUT", "/v1/plans")
    b.send("unknown route", "GET", "/v1/" + "a/" * 1000)
    # Item 2: uploads.
    for label, (urdf, spec_doc, _) in HUGE.items():
        b.upload(label, urdf, spec_doc)
    for label, (urdf, _) in BAD_KINEMATICS.items():
        b.upload(label, urdf, spec("kin", 1))
    b.upload("2000 joints", hand_urdf(1, 2000), spec("j2000", 1))
    b.upload("100 fingers named", hand_urdf(100, 1), spec("f100", 100))
    b.upload("200 fingers", hand_urdf(200, 1), spec("f200", 8))
    b.upload(
        "spec nested 5000",
        hand_urdf(1, 4),
        '{"name": "deep", "palm_frame": "palm", "fingers": ' + "[" * 5000 + "]" * 5000 + "}",
    )
    b.upload("spec not JSON", hand_urdf(1, 4), "{name: deep")
    b.upload("spec empty", hand_urdf(1, 4), "")
    b.upload("spec of another kind", hand_urdf(1, 4), {**spec("armish", 1), "kind": "arm"})
    b.upload("spec frame missing", hand_urdf(1, 4), {**spec("nof", 1), "palm_frame": "nope"})
    b.upload(
        "tip radius 1e300",
        hand_urdf(1, 4),
        {**spec("tr", 1), "fingers": {"f0": {"tip_frame": "f0_tip", "tip_radius": 1e300}}},
    )
    b.upload("URDF empty", "", spec("empty", 1))
    b.upload("URDF not XML", "not xml at all", spec("nox", 1))
    b.upload("URDF binary", "\x00\x01\x02" * 100, spec("bin", 1))
    b.upload(
        "URDF with DTD",
        '<?xml version="1.0"?><!DOCTYPE robot [<!ELEMENT robot ANY>]>'
        + hand_urdf(1, 4).split("?>", 1)[1],
        spec("dtd", 1),
    )
    lol = (
        '<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
        + "".join(
            f'<!ENTITY lol{k} "{("&lol" + str(k - 1) + ";") * 10 if k else "&lol;" * 10}">'
            for k in range(10)
        )
        + ']><robot name="&lol9;"/>'
    )
    b.upload("billion laughs", lol, spec("lol", 1))
    b.upload(
        "external entity",
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        '<robot name="&x;"/>',
        spec("xxe", 1),
    )
    b.upload(
        "mesh reference",
        hand_urdf(1, 4).replace('<sphere radius="0.009"/>', '<mesh filename="/etc/passwd"/>'),
        spec("mesh", 1),
    )
    b.upload(
        "URDF over the upload limit",
        hand_urdf(1, 4) + "<!--" + "x" * URDF_LIMIT + "-->",
        spec("big", 1),
    )
    b.send(
        "upload without a file",
        "POST",
        "/v1/models/hands",
        data={"spec": json.dumps(spec("nofile", 1))},
    )
    b.send(
        "upload URDF not UTF-8",
        "POST",
        "/v1/models/hands",
        files={"urdf": ("h.urdf", b"\xff\xfe\x00<robot/>")},
        data={"spec": json.dumps(spec("latin", 1))},
    )
    b.send(
        "upload spec 30 KB",
        "POST",
        "/v1/models/hands",
        files={"urdf": ("h.urdf", hand_urdf(1, 4))},
        data={"spec": json.dumps({**spec("long", 1), "pad": "x" * 30_000})},
    )
    return b


# --- (b) the event-loop stall probe -----------------------------------------------------------


def probe_while(
    url: str, load: Callable[[int], int], n: int, clients: int, min_s: float
) -> tuple[list[float], list[int]]:
    """/healthz on one kept-alive connection every ~10 ms while loads run on ``clients``
    threads, in batches of ``n`` until ``min_s`` has passed: the answer times [s] and the
    loads' status codes."""
    times: list[float] = []
    failed: list[str] = []
    done = threading.Event()

    def probe() -> None:
        with httpx.Client(base_url=url, timeout=60) as c:
            while not done.is_set():
                t0 = time.perf_counter()
                r = c.get("/healthz")
                times.append(time.perf_counter() - t0)
                if r.status_code != 200:
                    failed.append(r.text)
                time.sleep(0.01)

    t = threading.Thread(target=probe)
    t.start()
    try:
        while not times:
            time.sleep(0.001)
        codes, t0 = [], time.monotonic()
        with ThreadPoolExecutor(clients) as ex:  # batches of n until min_s has passed
            while not codes or time.monotonic() - t0 < min_s:
                codes += list(ex.map(load, range(len(codes), len(codes) + n)))
    finally:
        done.set()
        t.join()
    if failed:
        codes.append(-len(failed))
    return times, codes


def stalls(url: str, quick: bool) -> list[dict[str, object]]:
    n = 4 if quick else 8
    with httpx.Client(base_url=url, timeout=300) as c:
        made = c.post("/v1/plans", json=_doc("fig5_index_isotropic"))
        loc = made.headers["location"]
        big = _doc("fig4_two_sites") | {"pad": "x" * 900_000}
        urdfs = list(HUGE.values())

        def figure(k: int) -> int:
            return c.get(loc + "/figure.png").status_code

        def commands(k: int) -> int:
            return c.get(loc + "/commands", params={"format": "val2", "arm": "ur5"}).status_code

        def body(k: int) -> int:
            return c.post("/v1/plans", json=big).status_code

        def upload(k: int) -> int:
            urdf, spec_doc, _ = urdfs[k % len(urdfs)]
            r = c.post(
                "/v1/models/hands",
                files={"urdf": ("h.urdf", urdf)},
                data={"spec": json.dumps(spec_doc)},
            )
            return r.status_code

        def plans(k: int) -> int:
            doc = _doc("fig7_thumb_index")
            doc["friction"] = 0.5 + 0.003 * k + (0.001 if quick else 0)  # new plans
            return c.post("/v1/plans", json=doc).status_code

        def mixed(k: int) -> int:
            return (figure, commands, body, upload, plans)[k % 5](k + 100)

        def idle(k: int) -> int:
            time.sleep(0.5)
            return 0

        rows = []
        for label, load, count in (
            ("nothing (the machine's own noise)", idle, 4),
            ("figures (GET figure.png)", figure, n),
            ("command packets (val2, ur5)", commands, n),
            ("900 KB bodies (422)", body, n),
            ("uploads over the limits (422)", upload, 2 * n),
            ("new plans (fig7 thumb-index)", plans, n),
            ("all of the above at once", mixed, 2 * n),
        ):
            times, codes = probe_while(url, load, count, 4, 1.0 if quick else 3.0)
            ms = sorted(1000 * t for t in times)
            rows.append(
                {
                    "load": label,
                    "requests": len([c for c in codes if c >= 0]),
                    "codes": dict(Counter(codes)),
                    "probes": len(ms),
                    "median_ms": statistics.median(ms),
                    "p99_ms": ms[min(len(ms) - 1, int(0.99 * len(ms)))],
                    "max_ms": ms[-1],
                }
            )
    return rows


# --- (c) memory per rejected upload -----------------------------------------------------------


def memory(server: Server, quick: bool) -> dict[str, object]:
    assert server.proc is not None
    pid, urdfs = server.proc.pid, [*HUGE.values()]
    urdfs.append((hand_urdf(1, 2000), spec("j2000", 1), ""))
    urdfs.append((hand_urdf(1, 4) + "<!--" + "x" * URDF_LIMIT + "-->", spec("big", 1), ""))
    rounds = 2 if quick else 5
    with httpx.Client(base_url=server.url, timeout=120) as c:

        def once(urdf: str, spec_doc: dict) -> int:
            r = c.post(
                "/v1/models/hands",
                files={"urdf": ("h.urdf", urdf)},
                data={"spec": json.dumps(spec_doc)},
            )
            return r.status_code

        for urdf, spec_doc, _ in urdfs:  # one of each first: imports, allocator pools
            once(urdf, spec_doc)
        before, steps, codes = rss_mb(pid), [], Counter()
        for _ in range(rounds):
            for urdf, spec_doc, _ in urdfs:
                r0 = rss_mb(pid)
                codes[once(urdf, spec_doc)] += 1
                steps.append(rss_mb(pid) - r0)
        after = rss_mb(pid)
    k = rounds * len(urdfs)
    return {
        "uploads": k,
        "codes": dict(codes),
        "rss_before_mb": before,
        "rss_after_mb": after,
        "per_upload_mb": (after - before) / k,
        "largest_step_mb": max(steps),
    }


# --- (d) kill -9 and (e) concurrency ----------------------------------------------------------


def kill_9(tmp: Path, cache: Path, samples: int, quick: bool) -> dict[str, object]:
    n = 4 if quick else 8
    s = start(tmp, cache, samples, workers=1)
    try:
        done = []
        for k in range(2):
            doc = _doc("fig4_two_sites")
            doc["friction"] = 0.31 + 0.1 * k
            done.append(httpx.post(s.url + "/v1/plans", json=doc, timeout=300))
        jobs = [
            httpx.post(s.url + "/v1/plans", json=long_plan(6000 + k), headers=ASYNC, timeout=60)
            for k in range(n)
        ]
        end = time.monotonic() + 120
        while time.monotonic() < end:
            states = [httpx.get(s.url + j.headers["location"]).json().get("state") for j in jobs]
            if "running" in states:
                break
            time.sleep(0.05)
        s.stop(kill=True)
        t0 = time.monotonic()
        s.start()
        restart_s = time.monotonic() - t0
        outcome: Counter[str] = Counter()
        for j in jobs:
            g = httpx.get(s.url + j.headers["location"], timeout=30)
            if g.status_code == 404:
                outcome["missing"] += 1
            elif g.status_code == 202:
                outcome[f"not final ({g.json()['state']})"] += 1
            elif g.status_code == 500 and "stopped" in g.json().get("detail", ""):
                outcome["failed, reason given"] += 1
            else:
                outcome[f"final ({g.status_code})"] += 1
        kept = sum(
            httpx.get(s.url + r.headers["location"]).json() == r.json()
            for r in done
            if r.status_code == 201
        )
    finally:
        s.stop()
    lost = sum(v for k, v in outcome.items() if k == "missing" or k.startswith("not final"))
    return {
        "async_jobs": n,
        "outcome": dict(outcome),
        "lost": lost,
        "plans_done_before": len(done),
        "plans_kept": kept,
        "restart_s": restart_s,
    }


def identical(url: str) -> dict[str, object]:
    doc = _doc("fig7_thumb_index")
    doc["friction"] = 0.437

    def post(_: int) -> httpx.Response:
        return httpx.post(url + "/v1/plans", json=doc, timeout=300)

    t0 = time.perf_counter()
    with ThreadPoolExecutor(8) as ex:
        answers = list(ex.map(post, range(8)))
    return {
        "codes": dict(Counter(r.status_code for r in answers)),
        "ids": len({r.headers.get("location") for r in answers}),
        "same_body": all(r.content == answers[0].content for r in answers),
        "wall_s": time.perf_counter() - t0,
    }


def full_queue(tmp: Path, cache: Path, samples: int) -> dict[str, object]:
    s = start(tmp, cache, samples, workers=1, max_queued=1)
    try:
        with httpx.Client(base_url=s.url, timeout=120) as c:
            admitted = [
                c.post("/v1/plans", json=long_plan(7000 + k), headers=ASYNC) for k in range(2)
            ]
            refused = [
                c.post("/v1/plans", json=long_plan(7002 + k), headers=ASYNC) for k in range(3)
            ]
            refused.append(c.post("/v1/plans", json=_doc("fig4_two_sites")))  # sync
            joined = c.post("/v1/plans", json=long_plan(7000), headers=ASYNC)
            for r in admitted:
                c.delete(r.headers["location"])
            after = c.post("/v1/plans", json=_doc("fig4_two_sites"))
    finally:
        s.stop()
    return {
        "admitted": [r.status_code for r in admitted],
        "beyond": [r.status_code for r in refused],
        "retry_after": [r.headers.get("retry-after") for r in refused],
        "problem": all(r.headers.get("content-type") == PROBLEM for r in refused),
        "identical_joins": joined.status_code == 202
        and joined.json()["id"] == admitted[0].json()["id"],
        "after_drain": after.status_code,
    }


# --- main -------------------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer loads and rounds")
    ap.add_argument("--cache", type=Path, help="workspace cache (default: a temporary one)")
    ap.add_argument("--samples", type=int, default=2**16, help="workspace samples per finger")
    ap.add_argument("--json", type=Path, help="write the figures here too")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="hostile-"))
    cache = args.cache or tmp / "cache"
    out: dict[str, object] = {"cpus": os.cpu_count(), "quick": args.quick}
    t_all = time.monotonic()

    t0 = time.monotonic()
    (tmp / "a").mkdir()
    log(f"server, warm-up (cache {cache})")
    s = start(tmp / "a", cache, args.samples, max_uploaded_hands=5)
    out["startup_and_warm_up_s"] = time.monotonic() - t0
    try:
        t0 = time.monotonic()
        log("(a) battery")
        b = battery(s.url)
        out["battery"] = {
            "inputs": b.tried,
            "codes": dict(sorted(b.codes.items())),
            "undocumented_5xx": sum(
                v for k, v in b.codes.items() if (k >= 500 and k not in DOCUMENTED_5XX) or k == 0
            ),
            "offenders": b.bad,
            "class_like_names": b.class_names,
            "accepted": b.accepted,
            "s": time.monotonic() - t0,
        }
        log("(b) stall probe")
        out["stalls"] = stalls(s.url, args.quick)
        log("(c) memory")
        out["memory"] = memory(s, args.quick)
        log("(e) identical")
        out["identical"] = identical(s.url)
        out["server_alive"] = s.proc is not None and s.proc.poll() is None
    finally:
        s.stop()
    for sub in ("b", "c"):
        (tmp / sub).mkdir()
    log("(e) full queue")
    out["full_queue"] = full_queue(tmp / "b", cache, args.samples)
    log("(d) kill -9")
    out["kill_9"] = kill_9(tmp / "c", cache, args.samples, args.quick)
    out["total_s"] = time.monotonic() - t_all
    report(out)
    if args.json:
        args.json.write_text(json.dumps(out, indent=2, default=str))
    return 1 if out["battery"]["offenders"] else 0  # type: ignore[index]


def report(out: dict) -> None:
    b = out["battery"]
    print(
        f"# hostile.py ({out['cpus']} CPUs{', quick' if out['quick'] else ''}); "
        f"server start + warm-up {out['startup_and_warm_up_s']:.1f} s, "
        f"total {out['total_s']:.0f} s\n"
    )
    print("(a) battery")
    print(f"  inputs tried           {b['inputs']}  ({b['s']:.1f} s)")
    print("  responses              " + ", ".join(f"{k}: {v}" for k, v in b["codes"].items()))
    print(f"  undocumented 5xx       {b['undocumented_5xx']}")
    print(f"  offenders              {len(b['offenders'])}")
    for label, req, status, why in b["offenders"]:
        print(f"    - {label} | {req} -> {status}: {why[:300]}")
    print("  answered 2xx           " + "; ".join(b["accepted"]))
    print(f"  class-like names       {len(b['class_like_names'])}")
    for label, text in b["class_like_names"][:10]:
        print(f"    - {label}: {text[:200]}")
    print("\n(b) /healthz while the worst requests run (a probe every ~10 ms)")
    print(
        f"  {'load':34} {'reqs':>4} {'probes':>6} {'median ms':>9} {'p99 ms':>7} "
        f"{'max ms':>7}  codes"
    )
    for r in out["stalls"]:
        print(
            f"  {r['load']:34} {r['requests']:>4} {r['probes']:>6} {r['median_ms']:>9.1f} "
            f"{r['p99_ms']:>7.1f} {r['max_ms']:>7.1f}  {r['codes']}"
        )
    m = out["memory"]
    print("\n(c) server memory per rejected upload")
    print(
        f"  {m['uploads']} rejected uploads {m['codes']}: RSS {m['rss_before_mb']:.1f} -> "
        f"{m['rss_after_mb']:.1f} MB, {m['per_upload_mb']:.2f} MB each, "
        f"largest step {m['largest_step_mb']:.2f} MB"
    )
    k = out["kill_9"]
    print("\n(d) kill -9 of the server during async jobs (1 plan process)")
    print(
        f"  {k['async_jobs']} jobs: {k['outcome']}; lost {k['lost']}; plans kept "
        f"{k['plans_kept']}/{k['plans_done_before']}; restart {k['restart_s']:.1f} s"
    )
    i, q = out["identical"], out["full_queue"]
    print("\n(e) concurrency")
    print(
        f"  8 identical sync POSTs: {i['codes']}, {i['ids']} plan id(s), same body "
        f"{i['same_body']}, {i['wall_s']:.1f} s"
    )
    print(
        f"  full queue (1 process, 1 place): admitted {q['admitted']}, beyond {q['beyond']}, "
        f"Retry-After {q['retry_after']}, problem+json {q['problem']}, identical joins "
        f"{q['identical_joins']}, after the drain {q['after_drain']}"
    )
    print(f"\n  server alive after the battery and loads: {out['server_alive']}")


if __name__ == "__main__":
    sys.exit(main())

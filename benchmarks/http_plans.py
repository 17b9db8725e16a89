"""New plans over HTTP against the same plans in process: the service's overhead per plan
(the warm plan workers of service/plan_pool.py), and distinct plans per second from 1 and 2
clients. Run on a quiet machine: ``python benchmarks/http_plans.py [--plans N]``.

Each request is distinct (the friction differs by 1e-6 steps: a new plan id, the same
work), so the store's answer for an identical request never hides the planning."""

from __future__ import annotations

import argparse
import json
import queue
import statistics
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the repo root: tests/

from robot_models.workspace import BuildParameters
from schemas.plan import PlanRequest
from service.examples import examples_dir
from service.planning import run_plan
from tests.server import Server

SAMPLES = 2**16


def requests(name: str, n: int, offset: int) -> list[dict]:
    base = json.loads((examples_dir() / f"{name}.json").read_text())
    return [{**base, "friction": base.get("friction", 0.5) + 1e-6 * (offset + k)} for k in range(n)]


def in_process(docs: list[dict], cache: Path) -> list[float]:
    params = BuildParameters(samples=SAMPLES)
    out = []
    for d in docs:
        req = PlanRequest.model_validate(d)
        t0 = time.perf_counter()
        run_plan(req, cache, params, lambda f, m: None)
        out.append(time.perf_counter() - t0)
    return out


def over_http(url: str, docs: list[dict], clients: int) -> tuple[list[float], list[float], float]:
    """Each client a thread with its own keep-alive ``httpx.Client``, made before the clock
    starts: a client made per request (``httpx.post``) spends about 60 ms building its TLS
    context, which is the client's cost, not the service's. Returns the latencies, each
    plan's own planning time as it reports it (``solver.total_time_s``) and the wall time."""
    made: queue.Queue[httpx.Client] = queue.Queue()
    for _ in range(clients):
        made.put(httpx.Client(timeout=300))
    local = threading.local()

    def one(d: dict) -> tuple[float, float]:
        if not hasattr(local, "client"):
            local.client = made.get_nowait()  # at most ``clients`` threads
        t0 = time.perf_counter()
        r = local.client.post(url + "/v1/plans", json=d)
        r.raise_for_status()
        return time.perf_counter() - t0, float(r.json()["solver"]["total_time_s"])

    t0 = time.perf_counter()
    with ThreadPoolExecutor(clients) as ex:
        out = list(ex.map(one, docs))
    return [a for a, _ in out], [b for _, b in out], time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plans", type=int, default=24)
    ap.add_argument("--example", default="fig5_index_isotropic")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    cache = tmp / "cache"
    server = Server(tmp / "db.sqlite3", cache, SAMPLES)
    server.env["GRASP_SOCIETY_WORKERS"] = "2"
    server.start()
    try:
        url, n = server.url, args.plans
        while httpx.get(url + "/healthz").json()["status"] != "ok":  # the warm-up builds
            time.sleep(0.5)
        over_http(url, requests(args.example, 2, 10_000), 2)  # warm both workers (and builds)
        in_process(requests(args.example, 2, 20_000), cache)  # warm this process
        # The same requests in process, then over HTTP (new to the server: planned there).
        local = in_process(requests(args.example, n, 0), cache)
        seq, own, _ = over_http(url, requests(args.example, n, 0), 1)
        _, _, wall1 = over_http(url, requests(args.example, n, 2_000), 1)
        _, _, wall2 = over_http(url, requests(args.example, n, 3_000), 2)
    finally:
        server.stop()
    m_local, m_http = statistics.median(local), statistics.median(seq)
    print(f"example {args.example}, {n} distinct plans per row, workspace samples {SAMPLES}")
    print("| measure | value |\n|---|---:|")
    print(f"| in process, median per plan | {1e3 * m_local:.1f} ms |")
    print(f"| over HTTP (1 client), median per plan | {1e3 * m_http:.1f} ms |")
    print(f"| overhead per plan (medians' difference) | {1e3 * (m_http - m_local):.1f} ms |")
    paired = statistics.median(h - x for h, x in zip(seq, local, strict=True))
    print(f"| overhead per plan (median of each request's difference) | {1e3 * paired:.1f} ms |")
    beyond = statistics.median(h - p for h, p in zip(seq, own, strict=True))
    print(f"| latency less the worker's own planning time (median) | {1e3 * beyond:.1f} ms |")
    print(f"| distinct plans / s, 1 client | {n / wall1:.2f} |")
    print(f"| distinct plans / s, 2 clients (2 workers) | {n / wall2:.2f} |")
    print(f"| 2 clients / 1 client | {wall1 / wall2:.2f} |")


if __name__ == "__main__":
    main()

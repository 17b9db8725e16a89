"""Performance benchmarks: scaling, throughput, HTTP latency, workspace builds.

* plan time and per-iteration time against the number of contacts (1 to 4 fingers of the
  Utah/MIT-style hand on the 4 in cylinder) and against the task-set size;
* throughput: plans per second with 1 and 2 worker processes;
* HTTP latency p50 and p99 of POST /v1/plans (an already computed plan: the service's own
  cost) and of POST /v1/analyses under 1, 4 and 16 concurrent clients, live server on
  loopback (bounded: a fixed number of requests per level);
* workspace-model build time per finger and the cache-hit load time.

    python benchmarks/performance.py [--quick] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import queue
import statistics
import sys
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from robot_models.registry import load_hand
from robot_models.workspace import BuildParameters, WorkspaceModel, load_or_build
from schemas.plan import PlanRequest
from service.examples import examples_dir
from service.planning import plan_problem
from service.settings import get_settings
from solvers.society.conditioning_agent import plan

FINGER_SETS = [
    ["index"],
    ["thumb", "index"],
    ["thumb", "index", "middle"],
    ["thumb", "index", "middle", "ring"],
]


def _request(fingers: list[str], stability: list[float] | None = None) -> PlanRequest:
    doc = json.loads((examples_dir() / "fig7_four_fingers.json").read_text())
    doc["fingers"] = fingers
    if stability is not None:
        doc["task"]["stability"] = stability
    return PlanRequest.model_validate(doc)


def _median_plan(req: PlanRequest, repeat: int) -> tuple[float, float, int]:
    problem = plan_problem(req, get_settings().cache_dir)
    times, its = [], 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        p = plan(problem)
        times.append(time.perf_counter() - t0)
        its = max(p.iterations, 1)
    med = statistics.median(times)
    return med, med / its, its


def scaling(repeat: int) -> list[dict[str, object]]:
    rows = []
    for fingers in FINGER_SETS:
        med, per, its = _median_plan(_request(fingers), repeat)
        rows.append(
            {
                "axis": "contacts",
                "value": len(fingers),
                "plan_ms": 1e3 * med,
                "per_iteration_ms": 1e3 * per,
                "iterations": its,
            }
        )
    for k in (1, 2, 4, 6):  # task wrenches: 2 per degree of freedom with a magnitude
        stab = [1.0 if i < k else 0.0 for i in range(6)]
        med, per, its = _median_plan(_request(FINGER_SETS[-1], stab), repeat)
        rows.append(
            {
                "axis": "task wrenches",
                "value": 2 * k,
                "plan_ms": 1e3 * med,
                "per_iteration_ms": 1e3 * per,
                "iterations": its,
            }
        )
    return rows


def _plan_json(doc: str) -> float:
    req = PlanRequest.model_validate_json(doc)
    t0 = time.perf_counter()
    plan(plan_problem(req, get_settings().cache_dir))
    return time.perf_counter() - t0


def throughput(n_plans: int) -> list[dict[str, object]]:
    doc = _request(FINGER_SETS[1]).model_dump_json()
    rows = []
    for workers in (1, 2):
        with ProcessPoolExecutor(workers) as pool:
            list(pool.map(_plan_json, [doc] * workers))  # warm each worker
            t0 = time.perf_counter()
            list(pool.map(_plan_json, [doc] * n_plans))
            wall = time.perf_counter() - t0
        rows.append({"workers": workers, "plans": n_plans, "plans_per_s": n_plans / wall})
    return rows


def http_latency(requests_per_level: int) -> list[dict[str, object]]:
    import httpx

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the repo root: tests/
    from tests.server import Server

    tmp = Path(tempfile.mkdtemp())
    server = Server(
        tmp / "db.sqlite3", get_settings().cache_dir, get_settings().workspace_samples
    ).start()
    rows = []
    try:
        plan_body = json.loads((examples_dir() / "fig5_index_isotropic.json").read_text())
        analysis_body = json.loads((examples_dir() / "analysis_three_points.json").read_text())
        httpx.post(server.url + "/v1/plans", json=plan_body, timeout=300)  # computed once
        for route, body in (("/v1/plans", plan_body), ("/v1/analyses", analysis_body)):
            for clients in (1, 4, 16):
                # One keep-alive client per thread, made before the clock starts: a client
                # made per request (httpx.post) spends tens of ms on its TLS context.
                made: queue.Queue[httpx.Client] = queue.Queue()
                for _ in range(clients):
                    made.put(httpx.Client(timeout=120))
                local = threading.local()

                def one(
                    _: int,
                    route: str = route,
                    body: dict = body,
                    made: queue.Queue[httpx.Client] = made,
                    local: threading.local = local,
                ) -> float:
                    if not hasattr(local, "client"):
                        local.client = made.get_nowait()  # at most ``clients`` threads
                    t0 = time.perf_counter()
                    r = local.client.post(server.url + route, json=body)
                    r.raise_for_status()
                    return time.perf_counter() - t0

                with ThreadPoolExecutor(clients) as ex:
                    lat = sorted(ex.map(one, range(requests_per_level)))
                rows.append(
                    {
                        "route": route,
                        "clients": clients,
                        "requests": len(lat),
                        "p50_ms": 1e3 * lat[len(lat) // 2],
                        "p99_ms": 1e3 * lat[min(len(lat) - 1, int(0.99 * len(lat)))],
                    }
                )
    finally:
        server.stop()
    return rows


def workspace_builds(quick: bool) -> list[dict[str, object]]:
    rows = []
    tmp = Path(tempfile.mkdtemp())
    params = BuildParameters(samples=2**14) if quick else BuildParameters()
    for hand_name in ("utah_mit",) if quick else ("utah_mit", "allegro"):
        hand = load_hand(hand_name)
        for finger in hand.finger_names:
            t0 = time.perf_counter()
            m = load_or_build(hand, finger, tmp, params)
            build = time.perf_counter() - t0
            t0 = time.perf_counter()
            again = load_or_build(hand, finger, tmp, params)
            load = time.perf_counter() - t0
            assert isinstance(again, WorkspaceModel) and len(again.bins) == len(m.bins)
            rows.append(
                {
                    "hand": hand_name,
                    "finger": finger,
                    "bins": len(m.bins),
                    "build_s": build,
                    "cache_hit_ms": 1e3 * load,
                }
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    out = {
        "scaling": scaling(1 if args.quick else 3),
        "throughput": throughput(4 if args.quick else 12),
        "http": http_latency(16 if args.quick else 64),
        "workspace": workspace_builds(args.quick),
    }
    print("| axis | value | plan [ms] | per iteration [ms] | iterations |")
    print("|---|---:|---:|---:|---:|")
    for r in out["scaling"]:
        print(
            f"| {r['axis']} | {r['value']} | {r['plan_ms']:.0f} | {r['per_iteration_ms']:.1f} "
            f"| {r['iterations']} |"
        )
    print("\n| workers | plans | plans / s |\n|---:|---:|---:|")
    for r in out["throughput"]:
        print(f"| {r['workers']} | {r['plans']} | {r['plans_per_s']:.2f} |")
    t = out["throughput"]
    print(f"\nthroughput ratio 2 workers / 1: {t[1]['plans_per_s'] / t[0]['plans_per_s']:.2f}")
    print("\n| route | clients | requests | p50 [ms] | p99 [ms] |\n|---|---:|---:|---:|---:|")
    for r in out["http"]:
        print(
            f"| {r['route']} | {r['clients']} | {r['requests']} | {r['p50_ms']:.1f} | "
            f"{r['p99_ms']:.1f} |"
        )
    print("\n| hand | finger | bins | build [s] | cache hit [ms] |\n|---|---|---:|---:|---:|")
    for r in out["workspace"]:
        print(
            f"| {r['hand']} | {r['finger']} | {r['bins']} | {r['build_s']:.2f} | "
            f"{r['cache_hit_ms']:.1f} |"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()

"""Batch planning throughput: plans per second against workers (local engine with 1 and 2
worker processes, Ray local mode with 2 actors), start-up cost, and the overhead per task.

* **work**: N plan requests of the paper's Fig. 5 (the Utah/MIT-style index finger on the
  4 in cylinder, ``max_iterations`` 20) from N starts (``initial.contacts``), so every plan
  is distinct; **tiny**: the two-site Fig. 4 request stopped after 1 iteration (a few ms of
  planning: what remains is the engine's cost per task).
* **in-process**: the same requests through ``PlanRunner`` in this process, one after the
  other (the ceiling of one worker).
* **steady plans/s**: after each worker's first result (start-up excluded); **start-up**:
  from the run's start (Ray's ``init`` included) to the first result, less its plan time;
  **overhead / task** (one worker): 1 / (steady plans/s) less the mean plan time in the
  worker (pipe or Ray round trip, the driver's validation, journal and Parquet writes);
  **plan**: the median plan time inside the worker; **driver CPU / task**: the driving
  process's CPU time over the run per task (input validation, dispatch, the Ray client,
  journal and Parquet writes; not slowed by other load, it bounds how many tasks per second
  one driver can feed a cluster).

    python benchmarks/batch.py [--quick] [--plans N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from service.batch import LocalEngine, PlanRunner, RunnerConfig, read_tasks, run_batch
from service.batch.inputs import Task
from service.examples import examples_dir
from service.settings import get_settings


def _requests(kind: str, n: int) -> list[str]:
    name = "fig5_index_isotropic" if kind == "work" else "fig4_two_sites"
    base = json.loads((examples_dir() / f"{name}.json").read_text())
    out = []
    for k in range(n):
        doc = json.loads(json.dumps(base))
        doc["options"] = {"max_iterations": 20 if kind == "work" else 1}
        if kind == "work":
            doc["initial"] = {"contacts": {"index": {"u": 3.14 + 0.05 * k, "v": 0.01 * k}}}
        else:
            doc["initial"]["contacts"]["migrating"]["u"] = 0.3 + 0.01 * k
        out.append(json.dumps(doc))
    return out


def _run(path: Path, engine_of, config: RunnerConfig, workers: int) -> dict[str, float]:
    stamps: list[float] = []
    t0, cpu0 = time.monotonic(), time.process_time()

    def progress(p) -> None:
        if p.finished:
            stamps.append(time.monotonic())

    with tempfile.TemporaryDirectory() as out:
        report = run_batch(path, Path(out), engine_of, config, progress=progress)
        cpu = time.process_time() - cpu0
        seconds = [
            json.loads(line)["seconds"]
            for line in (Path(out) / "plans.jsonl").read_text().splitlines()
        ]
    n = report.planned
    if report.failed or n <= workers:
        raise SystemExit(f"benchmark run failed: {report}")
    steady = (n - workers) / (stamps[-1] - stamps[workers - 1])
    return {
        "plans": n,
        "steady": steady,
        "startup": stamps[0] - t0 - seconds[0],
        "plan_s": statistics.median(seconds),
        # the workers' time per task less the plan itself (after each worker's first)
        "overhead": workers / steady - statistics.mean(seconds[workers:]),
        "wall": stamps[-1] - t0,
        "driver_cpu": cpu / n,
    }


def _in_process(path: Path, config: RunnerConfig) -> float:
    runner = PlanRunner(config, "bench")
    tasks = [t for t in read_tasks(path) if isinstance(t, Task)]
    runner.run(tasks[0].plan_id, tasks[0].request_json)  # warm
    t0 = time.perf_counter()
    for t in tasks:
        runner.run(t.plan_id, t.request_json)
    return len(tasks) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer plans (a smoke run)")
    ap.add_argument("--plans", type=int, default=24, help="plans per run of the work set")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray rows")
    args = ap.parse_args()
    n = 6 if args.quick else args.plans
    s = get_settings()
    config = RunnerConfig(str(s.cache_dir), s.workspace_samples, s.workspace_resolution)
    rows = []
    ray_init = float("nan")
    if not args.no_ray:
        import ray

        t0 = time.monotonic()
        ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
        ray_init = time.monotonic() - t0
    with tempfile.TemporaryDirectory() as tmp:
        for kind, count in (("work", n), ("tiny", 4 * n)):
            path = Path(tmp) / f"{kind}.jsonl"
            path.write_text("\n".join(_requests(kind, count)) + "\n")
            rows.append((kind, "in-process", 1, {"steady": _in_process(path, config)}))
            for w in (1, 2):
                r = _run(path, lambda w=w: LocalEngine(config, w), config, w)
                rows.append((kind, "local", w, r))
            if not args.no_ray:
                from service.batch.ray_engine import RayEngine

                # Ray started once (ray_init); 2 actors on the work set against 2 local
                # workers, 1 actor on the tiny set for the cost per task.
                w = 2 if kind == "work" else 1
                r = _run(path, lambda w=w: RayEngine(config, "local", w), config, w)
                rows.append((kind, "ray (local mode)", w, r))
    if not args.no_ray:
        ray.shutdown()
    load = os.getloadavg()[0]
    print(f"{os.cpu_count()} CPUs, load average {load:.1f} at the end; ray.init {ray_init:.1f} s\n")
    print(
        "| work | engine | workers | plans | steady plans / s | start-up [s] | plan [ms] "
        "| overhead / task [ms] | driver CPU / task [ms] |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for kind, engine, w, r in rows:
        if "plans" not in r:
            print(f"| {kind} | {engine} | {w} | | {r['steady']:.2f} | | | | |")
            continue
        overhead = f"{1e3 * r['overhead']:.1f}" if w == 1 else "-"
        print(
            f"| {kind} | {engine} | {w} | {r['plans']} | {r['steady']:.2f} | "
            f"{r['startup']:.1f} | {1e3 * r['plan_s']:.0f} | {overhead} | "
            f"{1e3 * r['driver_cpu']:.1f} |"
        )
    by = {(k, e, w): r for k, e, w, r in rows}
    ratio = by[("work", "local", 2)]["steady"] / by[("work", "local", 1)]["steady"]
    print(f"\nwork: 2 local workers / 1: {ratio:.2f}x", end="")
    if not args.no_ray:
        ray_ratio = (
            by[("work", "ray (local mode)", 2)]["steady"] / by[("work", "local", 2)]["steady"]
        )
        print(f"; Ray (2) / local (2): {ray_ratio:.2f}x", end="")
    print()
    sys.stdout.flush()


if __name__ == "__main__":
    main()

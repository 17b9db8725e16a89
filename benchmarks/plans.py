"""Plan latency of the paper's experiments and the Allegro grasps.

For each example request: the median wall time of the whole plan (the Conditioning agent's
run, workspace models already loaded), the number of subproblem solves, the time spent
inside the solver libraries and its share of the total, the plan's iterations and result.
Single-threaded BLAS (one core). The paper's four-finger plan took 5.6 s of VAX 750 CPU.

    python benchmarks/plans.py [--repeat 5] [--json OUT]
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from schemas.plan import PlanRequest  # noqa: E402
from service.examples import EXAMPLE_PLANS, examples_dir  # noqa: E402
from service.planning import plan_problem  # noqa: E402
from service.settings import get_settings  # noqa: E402
from solvers.society.conditioning_agent import plan  # noqa: E402

EXAMPLES = examples_dir()
NAMES = list(EXAMPLE_PLANS)


def unit_solve_ms(repeat: int = 300) -> float:
    """The machine-independent unit: one bare 4-contact Clarabel SOCP solve (the capability
    problem, solver call only), median, measured in this run."""
    from robot_models.contact import PointContact
    from robot_models.surfaces import Cylinder
    from solvers.subproblems.capability import WrenchCapability
    from solvers.subproblems.contact_system import object_only_system

    cyl = Cylinder()
    cs = [
        PointContact(cyl.project([np.cos(a), np.sin(a), 0.05 * np.sin(3 * a)]), 0.5, 0.0508)
        for a in np.radians([0, 100, 200, 290])
    ]
    s = object_only_system(cs)
    cap = WrenchCapability(s.shape_key)
    d = np.array([0.3, -0.2, 1.0, 0.1, 0.0, -0.2])
    cap.solve(s, d)
    return 1e3 * float(np.median([cap.solve(s, d).info.solve_time_s for _ in range(repeat)]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    settings = get_settings()
    rows = []
    for name in NAMES:
        req = PlanRequest.model_validate_json((EXAMPLES / f"{name}.json").read_text())
        problem = plan_problem(req, settings.cache_dir)  # loads (or builds) workspace models
        times, results = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            results.append(plan(problem))
            times.append(time.perf_counter() - t0)
        r = results[int(np.argsort(times)[len(times) // 2])]
        wall = float(np.median(times))
        rows.append(
            {
                "example": name,
                "wall_ms": 1e3 * wall,
                "solves": r.solves,
                "solver_ms": 1e3 * r.solve_time_s,
                "solver_share": r.solve_time_s / wall,
                "iterations": r.iterations,
                "status": r.status,
                "task_error": r.error.error,
                "rank": r.metrics.wrench_rank,
                "force_closure": r.metrics.force_closure,
            }
        )
    unit = unit_solve_ms()
    print(f"unit: one bare 4-contact Clarabel SOCP solve = {1e3 * unit:.0f} us (this run)\n")
    print(
        "| example | wall [ms] | in units | solves | in solvers [ms] | share in solvers | "
        "iterations | status | task error | rank | closure |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---|---:|---:|:---:|")
    for x in rows:
        print(
            f"| {x['example']} | {x['wall_ms']:.0f} | {x['wall_ms'] / unit:.0f} | "
            f"{x['solves']} | {x['solver_ms']:.0f} | {100 * x['solver_share']:.0f} % | "
            f"{x['iterations']} | {x['status']} | {x['task_error']:.3g} | {x['rank']} | "
            f"{'yes' if x['force_closure'] else 'no'} |"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()

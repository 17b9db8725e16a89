"""How the planner's cost grows, each with a fitted power law (issue 15's scaling lever).

1. **The task-error subproblem** (the SOCP the prerogatives re-solve most) against the
   number of contacts n and the task set's size K: random contacts on a sphere with random
   ellipsoid capability sets (``service.solver_comparison.instances.random_grasp``), K task
   wrenches from the stability task with K/2 non-zero magnitudes (K = 1: the anticipated
   load alone). Median over ``--repeat`` re-solves with fresh data, the fast path (data
   written into the built program, Clarabel's solve, unpacking) and Clarabel's own solve;
   the fit is log t = a + b log n + c log K by least squares.
2. **Whole plans against contacts**: the synthetic many-fingered hand of
   ``benchmarks/many_fingers.py`` (n/2 fingers opposed by n/2 thumbs on a long cylinder;
   workspace models at 2^14 samples, built into a temp folder) for n = 2, 4, 8, 16, the fit
   t = a n^b of the plan and of one iteration; beside it the paper's Utah/MIT examples with 2,
   3 and 4 fingers (``examples/fig7_*``, the settings' workspace models), not in the fit
   (another hand and object).
3. **Whole plans against the task set's size**: Fig. 7's four-finger request with 1, 2, 4
   and 6 non-zero stability magnitudes (K = 2, 4, 8, 12) and the fit t = a K^c.

    python benchmarks/scaling.py [--repeat 100] [--plan-repeat 3] [--no-plans] [--json OUT]

Warm, one process, one thread; compare within a table (the machine is shared and noisy).
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.many_fingers import many_finger_hand, many_finger_problem  # noqa: E402
from robot_models.workspace import BuildParameters, load_or_build  # noqa: E402
from schemas.plan import PlanRequest  # noqa: E402
from service.examples import examples_dir  # noqa: E402
from service.planning import plan_problem  # noqa: E402
from service.settings import get_settings  # noqa: E402
from service.solver_comparison.instances import random_grasp  # noqa: E402
from solvers.programs.status import SolverOptions  # noqa: E402
from solvers.society.conditioning_agent import plan  # noqa: E402
from solvers.society.plan import GraspPlan, PlanProblem  # noqa: E402
from solvers.subproblems.task import TaskSet, task_set  # noqa: E402
from solvers.subproblems.task_error import TaskError  # noqa: E402

CONTACTS = (2, 3, 4, 6, 8, 12, 16)
TASK_SIZES = (1, 2, 4, 8, 12)
SYNTHETIC = (2, 4, 8, 16)
EXAMPLES = (("fig7_thumb_index", 2), ("fig7_three_fingers", 3), ("fig7_four_fingers", 4))
STABILITY_DOFS = (1, 2, 4, 6)  # non-zero stability magnitudes: K = 2, 4, 8, 12


def tasks_of_size(k: int, rng: np.random.Generator) -> TaskSet:
    """K task wrenches of the stability task's form (K = 1: the anticipated load alone)."""
    load = rng.normal(size=6) * 0.2
    if k == 1:
        return task_set(np.zeros(6), load)
    stability = np.zeros(6)
    stability[: k // 2] = 0.8
    return task_set(stability, load)


def fit(x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, float]:
    """Least squares on log t = X b (X: a column of ones and the logs of x, one column per
    variable); the coefficients and the largest relative error of the fitted times."""
    X = np.column_stack([np.ones(len(t)), np.log(x)])
    b, *_ = np.linalg.lstsq(X, np.log(t), rcond=None)
    return b, float(np.max(np.abs(np.exp(X @ b) / t - 1.0)))


def _fit_line(
    title: str, x: np.ndarray, t: list[float], names: tuple[str, ...], digits: int
) -> str:
    """One sentence: the fitted law t = a x_1^b_1 ... and its largest relative error."""
    b, worst = fit(x, np.asarray(t, float))
    law = " x ".join(f"{v}^{e:.2f}" for v, e in zip(names, b[1:], strict=True))
    a = f"{np.exp(b[0]):.{digits}f}"
    return f"{title}: t = {a} ms x {law} (largest relative error {100 * worst:.0f} %)."


def task_error_grid(repeat: int, seed: int = 0) -> list[dict]:
    rng = np.random.default_rng(seed)
    rows = []
    for n in CONTACTS:
        systems = [random_grasp(rng, n)[0] for _ in range(8)]
        for k in TASK_SIZES:
            T = tasks_of_size(k, rng)
            te = TaskError(systems[0].shape_key, T.size, SolverOptions())
            te.solve(systems[0], T)  # build and warm up
            total, bare, iters = [], [], []
            for r in range(repeat):
                t0 = time.perf_counter()
                res = te.solve(systems[r % len(systems)], T)
                total.append(time.perf_counter() - t0)
                bare.append(res.info.solve_time_s)
                iters.append(res.info.iterations)
            rows.append(
                {
                    "contacts": n,
                    "tasks": T.size,
                    "fast_ms": 1e3 * statistics.median(total),
                    "bare_ms": 1e3 * statistics.median(bare),
                    "iterations": statistics.median(iters),
                }
            )
    return rows


def _timed_plans(problem: PlanProblem, repeat: int) -> tuple[float, GraspPlan]:
    p = plan(problem)  # warm: programs built, caches filled
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        p = plan(problem)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), p


def _plan_row(label: str, n: int, k: int, med: float, p: GraspPlan) -> dict:
    return {
        "plan": label,
        "contacts": n,
        "tasks": k,
        "plan_ms": 1e3 * med,
        "iterations": p.iterations,
        "per_iteration_ms": 1e3 * med / max(p.iterations, 1),
        "solves": p.solves,
        "status": p.status,
    }


def synthetic_plans(repeat: int) -> list[dict]:
    cache = Path(tempfile.mkdtemp(prefix="grasp-scaling-"))
    rows = []
    for n in SYNTHETIC:
        hand = many_finger_hand(n)
        params = BuildParameters(samples=2**14)
        ws = {f: load_or_build(hand, f, cache, params) for f in hand.finger_names}
        med, p = _timed_plans(many_finger_problem(hand, ws), repeat)
        rows.append(_plan_row(f"synthetic {n}", n, 12, med, p))
    return rows


def _example(name: str) -> PlanRequest:
    return PlanRequest.model_validate_json((examples_dir() / f"{name}.json").read_text())


def example_plans(repeat: int) -> list[dict]:
    cache = get_settings().cache_dir
    rows = []
    for name, n in EXAMPLES:
        problem = plan_problem(_example(name), cache)
        med, p = _timed_plans(problem, repeat)
        k = task_set(problem.stability, problem.anticipated).size
        rows.append(_plan_row(name, n, k, med, p))
    return rows


def task_size_plans(repeat: int) -> list[dict]:
    cache = get_settings().cache_dir
    base = _example("fig7_four_fingers")
    rows = []
    for dofs in STABILITY_DOFS:
        stability = [1.0 if i < dofs else 0.0 for i in range(6)]
        task = base.task.model_copy(update={"stability": stability})
        problem = plan_problem(base.model_copy(update={"task": task}), cache)
        med, p = _timed_plans(problem, repeat)
        rows.append(_plan_row(f"fig7_four_fingers, {dofs} dof", 4, 2 * dofs, med, p))
    return rows


def _plan_table(rows: list[dict]) -> list[str]:
    out = [
        "| plan | contacts | K | plan [ms] | iterations | per iteration [ms] | solves | status |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['plan']} | {r['contacts']} | {r['tasks']} | {r['plan_ms']:.0f} | "
            f"{r['iterations']} | {r['per_iteration_ms']:.1f} | {r['solves']} | {r['status']} |"
        )
    return out


def markdown(grid: list[dict], plans: dict[str, list[dict]]) -> str:
    out = ["### The task-error SOCP: Clarabel's solve [ms] (fast path [ms]; iterations)", ""]
    out.append("| contacts \\ K | " + " | ".join(str(k) for k in TASK_SIZES) + " |")
    out.append("|---:|" + "---:|" * len(TASK_SIZES))
    by = {(r["contacts"], r["tasks"]): r for r in grid}
    for n in CONTACTS:
        cells = []
        for k in TASK_SIZES:
            r = by[(n, k)]
            cells.append(f"{r['bare_ms']:.2f} ({r['fast_ms']:.2f}; {r['iterations']:.0f})")
        out.append(f"| {n} | " + " | ".join(cells) + " |")
    X = np.array([[r["contacts"], r["tasks"]] for r in grid], float)
    for key, label in (("bare_ms", "Clarabel's solve"), ("fast_ms", "the fast path")):
        out += ["", _fit_line(f"Fit, {label}", X, [r[key] for r in grid], ("n", "K"), 3)]
    for title, rows in plans.items():
        if not rows:
            continue
        out += ["", f"### {title}", "", *_plan_table(rows)]
    syn = plans.get("Plans against contacts: the synthetic hand", [])
    if len(syn) >= 2:
        n = np.array([r["contacts"] for r in syn], float)
        for key, label in (("plan_ms", "plan"), ("per_iteration_ms", "one iteration")):
            title = f"Fit, the synthetic hand's {label}"
            out += ["", _fit_line(title, n, [r[key] for r in syn], ("n",), 1)]
    ks = plans.get("Plans against the task set's size: Fig. 7, four fingers", [])
    if len(ks) >= 2:
        k = np.array([r["tasks"] for r in ks], float)
        title = "Fit, Fig. 7's plan against K"
        out += ["", _fit_line(title, k, [r["plan_ms"] for r in ks], ("K",), 1)]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=100, help="re-solves per grid cell")
    ap.add_argument("--plan-repeat", type=int, default=3, help="plans per row (after a warm one)")
    ap.add_argument("--no-plans", action="store_true", help="the subproblem grid only")
    ap.add_argument("--json", default=None, help="write the rows here")
    args = ap.parse_args(argv)
    grid = task_error_grid(args.repeat)
    plans: dict[str, list[dict]] = {}
    if not args.no_plans:
        plans["Plans against contacts: the synthetic hand"] = synthetic_plans(args.plan_repeat)
        plans["Plans against contacts: the paper's Utah/MIT examples"] = example_plans(
            args.plan_repeat
        )
        plans["Plans against the task set's size: Fig. 7, four fingers"] = task_size_plans(
            args.plan_repeat
        )
    print(markdown(grid, plans))
    if args.json:
        Path(args.json).write_text(json.dumps({"grid": grid, "plans": plans}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

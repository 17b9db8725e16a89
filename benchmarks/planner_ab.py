"""Planner before / after in one run: a baseline checkout and this tree, alternately.

The machine is shared, so the two are never timed apart: every round runs one worker
process per variant in turn (``base``: the baseline ref's code, its defaults; ``virtual``:
this tree with the paper's virtual-displacement task step, i.e. every lever but the
gradient step; ``gradient``: this tree as it plans by default), each worker planning
every example warm (one untimed plan first) ``--repeat`` times on one core (single-threaded
BLAS) and measuring the unit, one bare 4-contact Clarabel capability SOCP, in the same
process. Reported: per example and variant the median over rounds of each worker's median
plan time [ms] and [units], the solves, the share of time outside the solvers, the status
and task error, and the ratios base / gradient and virtual / gradient.

    python benchmarks/planner_ab.py [--baseline REF] [--rounds 3] [--repeat 3]
        [--examples fig7_four_fingers,...] [--suite K] [--no-virtual] [--phases] [--json OUT]

``--suite K`` adds every K-th request of the grasp suite (``benchmarks/grasps.py``, seed 0),
written once by this tree so both variants plan the same requests; ``--no-virtual`` times
only ``base`` and ``gradient``. ``--phases`` also times the planner's phases (``PHASES``:
the closing search, its touches and parking, the screening, the task errors, the fingers'
IK, the twist derivative, the conic solves), each inclusive of what it calls, per plan,
and prints base against this tree per phase: where a lever acts, which a whole plan's
time on this shared machine may hide.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# phase -> where its functions are looked up when called ("module:attribute" or
# "module:Class.method"); a name a variant's code lacks is left out of its timing
PHASES = {
    "closing search": ("solvers.society.starts:closing_starts",),
    "closing touches": ("solvers.society.closing:closing_touches",),
    "parking": ("solvers.society.closing:park_idle", "solvers.society.initial_state:park_idle"),
    "screening": ("solvers.society.grasp_model:GraspModel.screen_error",),
    "task errors": ("solvers.society.grasp_model:GraspModel.error",),
    "finger IK": ("solvers.society.holding:HandSites.solve_fingers",),
    "twist derivative": ("solvers.society.holding:HandSites.twist_derivative",),
    "conic solves": ("solvers.programs.conic:ConicProgram.solve",),
}
DEFAULT_EXAMPLES = [
    "fig4_two_sites",
    "fig5_index_isotropic",
    "fig6_index_minus_y",
    "fig7_four_fingers",
    "fig7_three_fingers",
    "fig7_thumb_index",
    "allegro_sphere",
    "allegro_cylinder",
]


def _timed_phases() -> dict[str, float]:
    """Wrap every ``PHASES`` function so that its calls add their time [s] to its phase
    (the returned totals, which the caller resets)."""
    import importlib

    totals = dict.fromkeys(PHASES, 0.0)

    def wrap(phase: str, f: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                totals[phase] += time.perf_counter() - t0

        return timed

    for phase, names in PHASES.items():
        for name in names:
            module, attr = name.split(":")
            *owners, leaf = attr.split(".")
            try:
                owner = importlib.import_module(module)
                for o in owners:
                    owner = getattr(owner, o)
                setattr(owner, leaf, wrap(phase, getattr(owner, leaf)))
            except (ImportError, AttributeError):
                continue
    return totals


def worker(examples: list[str], repeat: int, method: str | None, phases: bool) -> None:
    """Plan each example warm ``repeat`` times; one JSON line per example on stdout."""
    import numpy as np

    sys.path.insert(0, str(Path.cwd()))  # the tree under test: benchmarks/plans.py's unit
    from benchmarks.plans import unit_solve_ms
    from schemas.plan import PlanRequest
    from service.examples import examples_dir
    from service.planning import plan_problem
    from service.settings import get_settings
    from solvers.society.conditioning_agent import plan

    unit = unit_solve_ms()
    totals = _timed_phases() if phases else {}
    for name in examples:
        path = Path(name) if name.endswith(".json") else examples_dir() / f"{name}.json"
        req = PlanRequest.model_validate_json(path.read_text())
        name = path.stem
        problem = plan_problem(req, get_settings().cache_dir)
        problem = dataclasses.replace(problem, deadline_s=600.0)
        if method is not None:
            problem = dataclasses.replace(problem, hand_method=method)
        plan(problem)  # warm: subproblems built, caches filled
        times, results = [], []
        totals.update(dict.fromkeys(totals, 0.0))
        for _ in range(repeat):
            t0 = time.perf_counter()
            results.append(plan(problem))
            times.append(time.perf_counter() - t0)
        r = results[int(np.argsort(times)[len(times) // 2])]
        wall = float(np.median(times))
        row = {
            "example": name,
            "wall_ms": 1e3 * wall,
            "unit_ms": unit,
            "units": 1e3 * wall / unit,
            "solves": r.solves,
            "outside_share": 1 - r.solve_time_s / wall,
            "status": r.status,
            "task_error": float(r.error.error),
            "force_closure": bool(r.metrics.force_closure),
            "phases_ms": {k: 1e3 * v / repeat for k, v in totals.items()},
        }
        print(json.dumps(row), flush=True)


def _run(
    tree: Path, examples: list[str], repeat: int, method: str | None, phases: bool
) -> list[dict]:
    # This script's worker for every variant (the tree's code through cwd and PYTHONPATH): a
    # baseline's own copy may predate the request files.
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker"]
    cmd += ["--examples", ",".join(examples), "--repeat", str(repeat)]
    if method is not None:
        cmd += ["--method", method]
    if phases:
        cmd += ["--phases"]
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="491a8d5", help="git ref of the code before")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--examples", default=",".join(DEFAULT_EXAMPLES))
    ap.add_argument("--suite", type=int, default=0, help="every K-th grasp-suite request too")
    ap.add_argument("--no-virtual", action="store_true", help="time base and gradient only")
    ap.add_argument("--phases", action="store_true", help="time the planner's phases too")
    ap.add_argument("--json", default=None)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--method", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    examples = args.examples.split(",")
    if args.worker:
        worker(examples, args.repeat, args.method, args.phases)
        return
    sys.path.insert(0, str(ROOT))
    from benchmarks.plan_fingerprints import checkout, request_files

    with tempfile.TemporaryDirectory(prefix="planner-ab-") as tmp:
        base = checkout(args.baseline, Path(tmp) / "base")
        if args.suite > 0:
            examples += map(str, request_files(Path(tmp) / "suite", False, args.suite))
        variants = {"base": (base, None), "virtual": (ROOT, "virtual"), "gradient": (ROOT, None)}
        if args.no_virtual:
            del variants["virtual"]
        rows: dict[tuple[str, str], list[dict]] = {}
        for _ in range(args.rounds):
            for v, (tree, method) in variants.items():
                for row in _run(tree, examples, args.repeat, method, args.phases):
                    rows.setdefault((row["example"], v), []).append(row)
    print(
        f"unit: one bare 4-contact Clarabel SOCP, measured in each worker; baseline "
        f"{args.baseline}; {args.rounds} rounds x {args.repeat} warm plans, one core\n"
    )
    print(
        "| example | variant | wall [ms] | units | unit [us] | solves | outside solvers | "
        "status | task error | closure |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---|---:|:---:|")
    summary = []
    for name in (Path(e).stem for e in examples):
        med = {}
        for v in variants:
            rs = rows[(name, v)]
            m = {k: statistics.median(r[k] for r in rs) for k in ("wall_ms", "units", "unit_ms")}
            last = rs[-1]
            med[v] = m
            print(
                f"| {name} | {v} | {m['wall_ms']:.0f} | {m['units']:.0f} | "
                f"{1e3 * m['unit_ms']:.0f} | {last['solves']} | "
                f"{100 * last['outside_share']:.0f} % | {last['status']} | "
                f"{last['task_error']:.3g} | {'yes' if last['force_closure'] else 'no'} |"
            )
        ratios = [
            med["base"]["wall_ms"] / med["gradient"]["wall_ms"],
            med["base"]["units"] / med["gradient"]["units"],
        ]
        if "virtual" in med:
            ratios.append(med["virtual"]["wall_ms"] / med["gradient"]["wall_ms"])
            ratios.append(med["base"]["wall_ms"] / med["virtual"]["wall_ms"])
        summary.append((name, ratios, med["base"]["wall_ms"], med["gradient"]["wall_ms"]))
    head = "| example | base / gradient (wall) | base / gradient (units) |"
    if "virtual" in variants:
        head += " virtual / gradient (wall): the gradient step | base / virtual (wall): the rest |"
    print("\n" + head)
    print("|---" + "|---:" * (head.count("|") - 2) + "|")
    for name, ratios, _, _ in summary:
        print(f"| {name} | " + " | ".join(f"{r:.2f}" for r in ratios) + " |")
    base_total = sum(b for *_, b, _ in summary)
    tree_total = sum(g for *_, g in summary)
    print(
        f"\nsummed medians: base {base_total:.0f} ms, this tree {tree_total:.0f} ms "
        f"({base_total / tree_total:.2f}x); median of the per-request ratios "
        f"{statistics.median(r[0] for _, r, _, _ in summary):.2f}"
    )
    if args.phases:
        _print_phases([Path(e).stem for e in examples], rows)
    if args.json:
        Path(args.json).write_text(
            json.dumps({f"{k[0]}/{k[1]}": v for k, v in rows.items()}, indent=2)
        )


def _print_phases(names: list[str], rows: dict[tuple[str, str], list[dict]]) -> None:
    """Per phase, summed over the requests: the median over rounds of each plan's phase
    time, base against this tree (``gradient``), and the phase's share of this tree's
    summed plan time."""
    print("\n| phase | base [ms] | this tree [ms] | base / this tree | share of this tree |")
    print("|---|---:|---:|---:|---:|")
    wall = sum(statistics.median(r["wall_ms"] for r in rows[(n, "gradient")]) for n in names)
    for phase in PHASES:
        t = {}
        for v in ("base", "gradient"):
            t[v] = sum(
                statistics.median(r.get("phases_ms", {}).get(phase, 0.0) for r in rows[(n, v)])
                for n in names
            )
        ratio = t["base"] / t["gradient"] if t["gradient"] > 0 else float("nan")
        print(
            f"| {phase} | {t['base']:.0f} | {t['gradient']:.0f} | {ratio:.2f} | "
            f"{100 * t['gradient'] / wall:.0f} % |"
        )


if __name__ == "__main__":
    main()

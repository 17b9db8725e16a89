"""One comparison run into a folder: random grasps of growing size and the examples' final
contact systems through every solver, then whole plans; results.md, results.json, plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from service.solver_comparison.collector import Collector
from service.solver_comparison.instances import random_grasp
from service.solver_comparison.lineup import plan_solvers, qp_lineup, socp_lineup
from service.solver_comparison.plots import plots
from service.solver_comparison.qp_rows import qp_rows
from service.solver_comparison.recorded import plan_states
from service.solver_comparison.report import markdown
from service.solver_comparison.socp_rows import socp_rows
from service.solver_comparison.timing import ProblemCache
from service.solver_comparison.whole_plans import whole_plans
from solvers.subproblems.task import task_set

PER_SIZE = 2  # random grasps per number of contacts


def run(out: Path, quick: bool = False) -> Path:
    """Compare the solvers into ``out`` and return the path of results.md. ``quick``: 1 and 4
    contacts and one example (under a minute) instead of 1 to 16 contacts and three."""
    out.mkdir(parents=True, exist_ok=True)
    socp, qp = socp_lineup(), qp_lineup()
    rng = np.random.default_rng(0)
    col, cache = Collector(), ProblemCache()
    sizes = [1, 4] if quick else [1, 2, 4, 8, 16]
    tasks = task_set(np.full(6, 0.8), np.array([0, 0, 0.3, 0, 0, 0]))
    for n in sizes:
        for _ in range(PER_SIZE):
            system, contacts = random_grasp(rng, n)
            socp_rows(col, cache, n, system, tasks, rng, socp)
            qp_rows(col, cache, n, system, contacts, tasks, rng, qp)
    recorded = (
        ["fig4_two_sites"] if quick else ["fig4_two_sites", "fig7_four_fingers", "allegro_sphere"]
    )
    for _label, system, _contacts, tks in plan_states(recorded):
        socp_rows(col, cache, system.n, system, tks, rng, socp)
    rows = col.table()
    plans = whole_plans(
        ["fig4_two_sites"] if quick else ["fig4_two_sites", "fig5_index_isotropic"],
        plan_solvers(),
    )
    files = plots(rows, out)
    (out / "results.json").write_text(json.dumps({"subproblems": rows, "plans": plans}, indent=2))
    (out / "results.md").write_text(markdown(rows, plans, files))
    return out / "results.md"

"""Compare solvers on the planner's real subproblems.

Instances: the final contact systems of real plans (the paper's experiments and the
Allegro grasps, from the examples) and random valid grasps with 1 to 16 contacts. Every
subproblem runs through every installed solver that applies: Clarabel and OSQP directly
(the fast path), and through cvxpy Clarabel, SCS, ECOS (SOCPs and QPs), OSQP, PIQP,
ProxQP, DAQP, HiGHS (QPs). Against a high-accuracy reference (Clarabel direct, tolerance
1e-10) it reports, per solver and subproblem: median and p90 time, iterations, status
counts, objective gap and constraint violation. Then whole plans with each SOCP solver.

    python benchmarks/compare_solvers.py OUT_DIR [--quick]
    grasp-society compare-solvers --out OUT_DIR [--quick]

OUT_DIR receives results.md, results.json and time-vs-size plots (PNG).
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np
from instances import random_grasp, random_reach

from robot_models.contact import PointContact
from solvers.programs.cvx import installed
from solvers.programs.status import SolverOptions
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.hand_step import HandStep
from solvers.subproblems.ik import DifferentialIK
from solvers.subproblems.migration import ObjectMigration, residual_jacobians
from solvers.subproblems.task import TaskSet, task_set
from solvers.subproblems.task_error import TaskError

L = 0.0508
SOCP_CVXPY = ("clarabel", "scs", "ecos")
QP_CVXPY = ("osqp", "clarabel", "scs", "ecos", "piqp", "proxqp", "daqp", "highs")
REF = SolverOptions(tolerance=1e-10, max_iterations=400)
LIMIT = 2.0  # [s] per solve: a solver that hangs (HiGHS on some tiny QPs) is cut off


def plan_states(names: list[str]) -> list[tuple[str, ContactSystem, list[PointContact], TaskSet]]:
    """The final contact systems of real plans (workspace models from the settings cache)."""
    from schemas.plan import PlanRequest
    from service.examples import examples_dir
    from service.planning import plan_problem
    from service.settings import get_settings
    from solvers.society.conditioning_agent import ConditioningAgent

    out = []
    for name in names:
        req = PlanRequest.model_validate_json((examples_dir() / f"{name}.json").read_text())
        agent = ConditioningAgent(plan_problem(req, get_settings().cache_dir))
        plan = agent.run()
        contacts = agent.model.contacts(plan.state)
        out.append((name, agent.model.system(plan.state, contacts), contacts, agent.tasks))
    return out


def cone_violation(system: ContactSystem, f: np.ndarray) -> float:
    """Largest violation of the friction cones and capability sets by forces (n, 3)."""
    v = np.maximum(np.hypot(f[:, 1], f[:, 2]) - system.friction * f[:, 0], 0.0)
    if system.kind == "ellipsoid":
        cap = np.maximum(np.linalg.norm(np.einsum("nij,nj->ni", system.A, f), axis=1) - 1, 0)
    else:
        cap = np.array(
            [np.max(np.abs(B @ fi) - b) for B, b, fi in zip(system.B, system.b, f, strict=True)]
        ).clip(0)
    return float(max(v.max(initial=0), cap.max(initial=0)))


class Collector:
    def __init__(self) -> None:
        self.rows: dict[tuple[str, str, int], dict[str, list]] = defaultdict(
            lambda: defaultdict(list)
        )

    def add(
        self,
        sub: str,
        solver: str,
        n: int,
        seconds: float,
        iterations: int,
        status: str,
        gap: float,
        violation: float,
    ) -> None:
        r = self.rows[(sub, solver, n)]
        r["t"].append(seconds)
        r["it"].append(iterations)
        r["status"].append(status)
        r["gap"].append(gap)
        r["viol"].append(violation)

    def table(self) -> list[dict[str, object]]:
        out = []
        for (sub, solver, n), r in sorted(self.rows.items()):
            t = np.array(r["t"]) * 1e3
            ok = [
                g
                for g, s in zip(r["gap"], r["status"], strict=True)
                if s in ("optimal", "inaccurate") and np.isfinite(g)
            ]
            vi = [
                v
                for v, s in zip(r["viol"], r["status"], strict=True)
                if s in ("optimal", "inaccurate") and np.isfinite(v)
            ]
            counts: dict[str, int] = defaultdict(int)
            for s in r["status"]:
                counts[s] += 1
            out.append(
                {
                    "subproblem": sub,
                    "solver": solver,
                    "contacts": n,
                    "median_ms": float(np.median(t)),
                    "p90_ms": float(np.percentile(t, 90)),
                    "iterations": float(np.median(r["it"])),
                    "statuses": dict(counts),
                    "max_gap": float(max(ok)) if ok else None,
                    "max_violation": float(max(vi)) if vi else None,
                }
            )
        return out


_BUILT: dict[tuple[object, ...], object] = {}


def built(kind: str, opt: SolverOptions, key: tuple[object, ...], make: Callable[[], object]):
    """One problem object per (subproblem, solver, shape), as the planner keeps them: the
    timings below are re-solves, not first builds."""
    k = (kind, opt, key)
    if k not in _BUILT:
        _BUILT[k] = make()
    return _BUILT[k]


def timed(call: Callable[[], object], warm: bool = True) -> tuple[object, float]:
    """The second of two calls, timed (the first may compile the problem)."""
    if warm:
        call()
    t0 = time.perf_counter()
    out = call()
    return out, time.perf_counter() - t0


def socp_rows(
    col: Collector,
    label_n: int,
    system: ContactSystem,
    tasks: TaskSet,
    rng: np.random.Generator,
    solvers: list[tuple[str, SolverOptions]],
) -> None:
    key = system.shape_key
    d = rng.normal(size=6)
    w = system.wrench(np.tile([0.3, 0.0, 0.0], (system.n, 1))) * 0.5  # a balanceable load
    ref_cap = WrenchCapability(key, REF).solve(system, d)
    ref_err = TaskError(key, tasks.size, REF).solve(system, tasks)
    ref_gf = {
        o: GraspForceOptimization(key, o, REF).solve(system, w)
        for o in ("min_internal", "max_margin")
    }
    for name, opt in solvers:
        cap = built("cap", opt, key, lambda opt=opt: WrenchCapability(key, opt))
        res, s = timed(lambda cap=cap: cap.solve(system, d))
        u = d / np.linalg.norm(d)
        ok = res.info.status.usable
        viol = (
            max(
                cone_violation(system, res.forces),
                float(np.linalg.norm(system.wrench(res.forces) - res.value * u)),
            )
            if ok
            else np.nan
        )
        col.add(
            "capability",
            name,
            label_n,
            s,
            res.info.iterations,
            str(res.info.status),
            abs(res.value - ref_cap.value) if ok else np.nan,
            viol,
        )
        te = built("te", opt, (key, tasks.size), lambda opt=opt: TaskError(key, tasks.size, opt))
        res, s = timed(lambda te=te: te.solve(system, tasks))
        ok = res.info.status.usable
        viol = max(cone_violation(system, f) for f in res.forces) if ok else np.nan
        col.add(
            "task_error",
            name,
            label_n,
            s,
            res.info.iterations,
            str(res.info.status),
            abs(res.error - ref_err.error) if ok else np.nan,
            viol,
        )
        for o, ref in ref_gf.items():
            gf = built(o, opt, key, lambda opt=opt, o=o: GraspForceOptimization(key, o, opt))
            res, s = timed(lambda gf=gf: gf.solve(system, w))
            ok = res.info.status.usable and ref.info.status.usable
            if o == "min_internal":
                gap = abs(float(np.sum(res.forces**2)) - float(np.sum(ref.forces**2)))
            else:
                gap = abs(res.margin - ref.margin)
            viol = (
                max(
                    cone_violation(system, res.forces),
                    float(np.linalg.norm(system.wrench(res.forces) - w)),
                )
                if ok
                else np.nan
            )
            col.add(
                f"grasp_forces/{o}",
                name,
                label_n,
                s,
                res.info.iterations,
                str(res.info.status),
                gap if ok else np.nan,
                viol,
            )


def qp_rows(
    col: Collector,
    label_n: int,
    system: ContactSystem,
    contacts: list[PointContact],
    tasks: TaskSet,
    rng: np.random.Generator,
    solvers: list[tuple[str, SolverOptions]],
) -> None:
    n = system.n
    r0 = TaskError(system.shape_key, tasks.size).solve(system, tasks)
    D = residual_jacobians(
        r0, np.stack([c.derivative_wrench_matrices() for c in contacts]), list(range(n))
    )
    reach2 = random_reach(rng, n, 2)
    reach6 = random_reach(rng, n, 6)
    A = rng.normal(size=(6, 6))
    H, g = A.T @ A + 0.1 * np.eye(6), rng.normal(size=6)
    J, e, q = rng.normal(size=(3, 4)) * 0.05, rng.normal(size=3) * 1e-3, np.zeros(4)
    lo, hi = -0.3 * np.ones(4), 0.3 * np.ones(4)

    def mig(opt: SolverOptions):
        m = built("mig", opt, (n,), lambda: ObjectMigration([4] * n, opt))
        return m.solve(r0.residuals, D, reach2, 0.003)

    def hs(opt: SolverOptions):
        h = built("hs", opt, (n,), lambda: HandStep([4] * n, opt))
        return h.solve(H, g, reach6, 0.005, 0.05)

    def ik(opt: SolverOptions):
        k = built("ik", opt, (4,), lambda: DifferentialIK(4, 3, opt))
        return k.step(J, e, q, lo, hi, 0.2, 1e-6, closed_form=False)

    refs = {"migration_qp": mig(REF), "hand_step_qp": hs(REF), "ik_qp_step": ik(REF)}

    def objective(sub: str, res) -> float:
        if sub == "migration_qp":
            return float(res.predicted_error)
        if sub == "hand_step_qp":
            return float(res.predicted_change)
        return float(np.sum((J @ res.x - e) ** 2))

    def violation(sub: str, res) -> float:
        if sub == "ik_qp_step":
            x = res.x
            return float(max(np.max(lo - x), np.max(x - hi), 0.0))
        steps = res.steps.reshape(-1) if sub == "migration_qp" else res.twist
        bound = 0.003 if sub == "migration_qp" else np.array([0.005] * 3 + [0.05] * 3)
        v = float(np.max(np.abs(steps) - bound, initial=0.0))
        reach = reach2 if sub == "migration_qp" else reach6
        for k, (rr, dq) in enumerate(zip(reach, res.joint_steps, strict=True)):
            st = res.steps[k] if sub == "migration_qp" else res.twist
            v = max(
                v,
                float(np.linalg.norm(rr.J @ dq - rr.M @ st)),
                float(np.max(np.maximum(rr.lower - dq, dq - rr.upper), initial=0.0)),
            )
        return max(v, 0.0)

    for name, opt in solvers:
        for sub, fn in (("migration_qp", mig), ("hand_step_qp", hs), ("ik_qp_step", ik)):
            res, s = timed(lambda fn=fn, opt=opt: fn(opt))
            ok = res.info.status.usable
            gap = abs(objective(sub, res) - objective(sub, refs[sub])) if ok else np.nan
            col.add(
                sub,
                name,
                label_n,
                s,
                res.info.iterations,
                str(res.info.status),
                gap,
                violation(sub, res) if ok else np.nan,
            )


def whole_plans(names: list[str], socp: list[str]) -> list[dict[str, object]]:
    from schemas.plan import PlanRequest
    from service.examples import examples_dir
    from service.planning import plan_problem
    from service.settings import get_settings
    from solvers.society.conditioning_agent import plan

    out = []
    for name in names:
        req = PlanRequest.model_validate_json((examples_dir() / f"{name}.json").read_text())
        for solver in socp:
            doc = json.loads(req.model_dump_json())
            doc["options"]["solver"] = solver
            problem = plan_problem(PlanRequest.model_validate(doc), get_settings().cache_dir)
            t0 = time.perf_counter()
            p = plan(problem)
            out.append(
                {
                    "example": name,
                    "solver": solver,
                    "wall_ms": 1e3 * (time.perf_counter() - t0),
                    "status": p.status,
                    "task_error": p.error.error,
                    "rank": p.metrics.wrench_rank,
                    "solves": p.solves,
                }
            )
    return out


def plots(rows: list[dict[str, object]], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for sub in sorted({str(r["subproblem"]) for r in rows}):
        fig, ax = plt.subplots(figsize=(6, 4))
        for solver in sorted({str(r["solver"]) for r in rows if r["subproblem"] == sub}):
            pts = sorted(
                (int(r["contacts"]), float(r["median_ms"]))
                for r in rows
                if r["subproblem"] == sub and r["solver"] == solver and int(r["contacts"]) > 0
            )
            if pts:
                ax.plot(*zip(*pts, strict=True), "o-", label=solver)
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("contacts")
        ax.set_ylabel("median time [ms]")
        ax.set_title(sub)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
        name = f"time_{sub.replace('/', '_')}.png"
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        files.append(name)
    return files


def run(out: Path, quick: bool = False) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    have = set(installed())
    socp = [("clarabel (direct)", SolverOptions())] + [
        (
            f"{s} (cvxpy)",
            SolverOptions(solver=s, backend="cvxpy", tolerance=1e-8, time_limit_s=LIMIT),
        )
        for s in SOCP_CVXPY
        if s in have
    ]
    qp = [
        ("osqp (direct)", SolverOptions(solver="osqp", tolerance=1e-6)),
        ("clarabel (direct)", SolverOptions()),
    ] + [
        (
            f"{s} (cvxpy)",
            SolverOptions(solver=s, backend="cvxpy", tolerance=1e-6, time_limit_s=LIMIT),
        )
        for s in QP_CVXPY
        if s in have
    ]
    rng = np.random.default_rng(0)
    col = Collector()
    sizes = [1, 4] if quick else [1, 2, 4, 8, 16]
    per_size = 2
    tasks = task_set(np.full(6, 0.8), np.array([0, 0, 0.3, 0, 0, 0]))
    for n in sizes:
        for _ in range(per_size):
            system, contacts = random_grasp(rng, n)
            socp_rows(col, n, system, tasks, rng, socp)
            qp_rows(col, n, system, contacts, tasks, rng, qp)
    recorded = (
        ["fig4_two_sites"] if quick else ["fig4_two_sites", "fig7_four_fingers", "allegro_sphere"]
    )
    for _label, system, _contacts, tks in plan_states(recorded):
        socp_rows(col, system.n, system, tks, rng, socp)
    rows = col.table()
    plans = whole_plans(
        ["fig4_two_sites"] if quick else ["fig4_two_sites", "fig5_index_isotropic"],
        [s for s in ("clarabel", *SOCP_CVXPY[1:]) if s in have],
    )
    files = plots(rows, out)
    (out / "results.json").write_text(json.dumps({"subproblems": rows, "plans": plans}, indent=2))
    md = [
        "| subproblem | solver | contacts | median [ms] | p90 [ms] | iterations | statuses "
        "| max objective gap | max violation |",
        "|---|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        st = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
        gap = "-" if r["max_gap"] is None else f"{r['max_gap']:.1e}"
        vio = "-" if r["max_violation"] is None else f"{r['max_violation']:.1e}"
        md.append(
            f"| {r['subproblem']} | {r['solver']} | {r['contacts']} | "
            f"{r['median_ms']:.3f} | {r['p90_ms']:.3f} | {r['iterations']:.0f} | {st} | "
            f"{gap} | {vio} |"
        )
    md += [
        "",
        "| plan | solver | wall [ms] | status | task error | rank | solves |",
        "|---|---|---:|---|---:|---:|---:|",
    ]
    for p in plans:
        md.append(
            f"| {p['example']} | {p['solver']} | {p['wall_ms']:.0f} | {p['status']} | "
            f"{p['task_error']:.4g} | {p['rank']} | {p['solves']} |"
        )
    md += ["", "Plots: " + ", ".join(files)]
    (out / "results.md").write_text("\n".join(md) + "\n")
    return out / "results.md"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--quick", action="store_true", help="a small run, under a minute")
    args = ap.parse_args()
    print(run(args.out, args.quick).read_text())


if __name__ == "__main__":
    main()

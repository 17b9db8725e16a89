"""The comparison as markdown: one table of subproblem rows, one of whole plans, the plots."""

from __future__ import annotations

from service.solver_comparison.collector import Row
from service.solver_comparison.whole_plans import PlanRow


def markdown(rows: list[Row], plans: list[PlanRow], files: list[str]) -> str:
    """results.md: the tables as in docs/solvers.md, the plot files listed last."""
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
    return "\n".join(md) + "\n"

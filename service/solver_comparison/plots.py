"""Time-vs-size plots: the median time of every solver per subproblem (PNG)."""

from __future__ import annotations

from pathlib import Path

from service.solver_comparison.collector import Row


def plots(rows: list[Row], out: Path) -> list[str]:
    """One log-log plot per subproblem into ``out``; the file names written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for sub in sorted({r["subproblem"] for r in rows}):
        fig, ax = plt.subplots(figsize=(6, 4))
        for solver in sorted({r["solver"] for r in rows if r["subproblem"] == sub}):
            pts = sorted(
                (r["contacts"], r["median_ms"])
                for r in rows
                if r["subproblem"] == sub and r["solver"] == solver and r["contacts"] > 0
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

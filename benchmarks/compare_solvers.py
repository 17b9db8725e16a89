"""Compare solvers on the planner's real subproblems (service.solver_comparison).

    python benchmarks/compare_solvers.py OUT_DIR [--quick]
    grasp-society compare-solvers --out OUT_DIR [--quick]

OUT_DIR receives results.md, results.json and time-vs-size plots (PNG).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from service.solver_comparison import run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--quick", action="store_true", help="a small run, under a minute")
    args = ap.parse_args()
    print(run(args.out, args.quick).read_text())


if __name__ == "__main__":
    main()

"""``grasp-society compare-solvers``: every installed solver on the planner's subproblems."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def add(sub: Any) -> None:
    p = sub.add_parser(
        "compare-solvers",
        help="time every installed solver on the planner's subproblems",
        description="Time every installed solver on the planner's subproblems. Example: "
        "grasp-society compare-solvers --quick --out out/solvers",
    )
    p.add_argument("--out", default="out/solvers", help="folder for results.md/.json, plots")
    p.add_argument("--quick", action="store_true", help="a small run, under a minute")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from service.solver_comparison import run as compare

    print(
        f"comparing solvers ({'quick' if args.quick else 'full'} run) into {args.out}",
        file=sys.stderr,
        flush=True,
    )
    print(compare(Path(args.out), args.quick).read_text())
    return 0

"""``grasp-society figures``: plan the paper's experiments and draw their figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from service.cli.common import UsageError, build_parameters, progress_line, write_atomic


def add(sub: Any) -> None:
    p = sub.add_parser(
        "figures",
        help="plan the paper's experiments and draw their figures",
        description="Plan each example and write <name>.png and <name>.json. Example: "
        "grasp-society figures --out docs/figures --only fig7_four_fingers",
    )
    p.add_argument("--out", default="docs/figures", help="folder for the PNGs and summaries")
    p.add_argument("--only", nargs="+", metavar="EXAMPLE", help="just these examples")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from schemas.plan import PlanRequest
    from service.examples import EXAMPLE_PLANS, examples_dir
    from service.figures import render, summary_json
    from service.planning import run_plan
    from service.settings import get_settings

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    settings, params = get_settings(), build_parameters()
    names = args.only or EXAMPLE_PLANS
    for name in names:
        if not (examples_dir() / f"{name}.json").is_file():
            raise UsageError(f"no example {name!r}; examples: {', '.join(EXAMPLE_PLANS)}")
    for k, name in enumerate(names, start=1):
        path = examples_dir() / f"{name}.json"
        print(f"[{k}/{len(names)}] {name}: planning", file=sys.stderr, flush=True)
        req = PlanRequest.model_validate_json(path.read_text(encoding="utf-8"))
        plan = run_plan(req, settings.cache_dir, params, progress_line)
        write_atomic(out / f"{name}.png", render(req, plan, name))
        write_atomic(out / f"{name}.json", summary_json(name, plan, params))
        print(
            f"{out / name}.png, .json: {plan.status}, task error {plan.metrics.task_error:.4g}, "
            f"rank {plan.metrics.wrench_rank}, {plan.solver.total_time_s:.2f} s"
        )
    return 0

"""``grasp-society simulate``: execute a plan's command packets in MuJoCo physics and report
whether the grasp holds (docs/physics.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from service.cli.common import (
    EXIT_PLAN_FAILED,
    build_parameters,
    load_request,
    progress_line,
    read_json,
    write_atomic,
)


def add(sub: Any) -> None:
    p = sub.add_parser(
        "simulate",
        help="execute a plan in MuJoCo physics: does the grasp hold?",
        description="Execute a plan's hand packets in MuJoCo (open, approach, guarded close, "
        "squeeze, settle, six pushes) and print the result. PLAN is a plan (give the request "
        "it was planned from with --request) or a plan request (planned first). Example: "
        "grasp-society simulate examples/fig7_three_fingers.json --out result.json. Exit "
        "code 1 when the grasp does not hold in every direction (the result is written).",
    )
    p.add_argument("plan", help="a plan (grasp-society plan --out) or a plan request")
    p.add_argument("--request", help="the plan's request (when PLAN is a plan)")
    p.add_argument("--out", help="write the result to this file instead of stdout")
    p.add_argument(
        "--thresholds",
        choices=("strict", "dexgraspbench"),
        default="strict",
        help="held: under 2 cm and 15 deg (strict), or 10 cm and any rotation",
    )
    p.add_argument("--push-time", type=float, default=1.0, help="[s] per direction")
    p.add_argument("--json", action="store_true", help="errors as JSON on stderr")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from schemas.plan import Plan, PlanRequest
    from schemas.simulation import SimulationOptions
    from service.cli.common import UsageError
    from service.cli.mesh_files import resolve_mesh_file
    from service.planning import check_fingers, plan_grasp, request_plan_id
    from service.settings import get_settings
    from service.simulation import plan_hand_commands, run_simulation

    options = load_options(SimulationOptions, args)
    data = read_json(args.plan)
    if isinstance(data, dict) and "id" in data and "status" in data:
        if args.request is None:
            raise UsageError("PLAN is a plan: give the request it was planned from (--request)")
        plan = load_request(args.plan, Plan)
        request = resolve_mesh_file(load_request(args.request, PlanRequest), None, args.request)
        hand = plan_hand_commands(plan)
    else:
        request = resolve_mesh_file(load_request(args.plan, PlanRequest), None, args.plan)
        check_fingers(request)
        pid = request_plan_id(request)
        planned = plan_grasp(
            request, pid, get_settings().cache_dir, build_parameters(), progress_line
        )
        plan, hand = planned.plan, planned.hand_commands
    sim = run_simulation(request, plan, hand, options)
    text = sim.model_dump_json(indent=2)
    if args.out:
        write_atomic(Path(args.out), (text + "\n").encode())
    else:
        print(text)
    if sim.status != "held":
        print(f"grasp-society: simulation {sim.status}: {sim.message}", file=sys.stderr)
        return EXIT_PLAN_FAILED
    return 0


def load_options(model: Any, args: argparse.Namespace) -> Any:
    from pydantic import ValidationError

    from service.cli.common import UsageError, validation_message

    try:
        return model(thresholds=args.thresholds, push_time=args.push_time)
    except ValidationError as exc:
        raise UsageError(validation_message(exc)) from exc

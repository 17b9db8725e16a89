"""``grasp-society plan``: synthesize a grasp from a JSON plan request."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from service.cli.common import (
    EXIT_PLAN_FAILED,
    UsageError,
    build_parameters,
    load_request,
    progress_line,
    write_atomic,
)

# A plan that ends in one of these is written out, and the command exits with 1.
FAILED_PLAN_STATUSES = ("unreachable", "infeasible", "deadline")


def add(sub: Any) -> None:
    p = sub.add_parser(
        "plan",
        help="synthesize a grasp (JSON plan request) and print the plan",
        description="Synthesize a grasp. Example: grasp-society plan "
        "examples/fig7_four_fingers.json --out plan.json. Exit code 1 when the plan is "
        "unreachable, infeasible or past its deadline (the plan is still written).",
    )
    p.add_argument("request", help="plan request file (see examples/fig*.json)")
    p.add_argument("--out", help="write the plan to this file instead of stdout")
    p.add_argument("--json", action="store_true", help="errors as JSON on stderr")
    p.add_argument(
        "--scene",
        metavar="FILE.glb",
        help="also write the plan's 3D scene as binary glTF (object, hand, contacts, forces)",
    )
    p.add_argument(
        "--hand-urdf",
        metavar="FILE",
        help="plan with this hand's URDF (with --hand-spec; replaces the request's hand)",
    )
    p.add_argument(
        "--hand-spec", metavar="FILE", help="the hand's spec, TOML or JSON (its 'urdf' unused)"
    )
    p.add_argument(
        "--package-dir",
        metavar="DIR",
        action="append",
        default=[],
        help="where package:// meshes lie (DIR/<pkg>/...); repeatable. Other meshes: "
        "relative to the URDF's folder",
    )
    p.add_argument(
        "--object",
        metavar="PATH",
        help="plan on this mesh (STL, OBJ, PLY, GLB; metres unless the request's mesh "
        "object gives a scale); replaces the request's object, keeping its pose and mass",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from schemas.plan import PlanRequest
    from service.planning import check_fingers, run_plan
    from service.settings import get_settings

    request = load_request(args.request, PlanRequest)
    if (args.hand_urdf is None) != (args.hand_spec is None):
        raise UsageError("--hand-urdf and --hand-spec go together")
    if args.hand_urdf is not None:
        from service.cli.hand_files import load_hand_files

        name = load_hand_files(args.hand_urdf, args.hand_spec, args.package_dir)
        request = request.model_copy(update={"hand": name})
    from service.cli.mesh_files import resolve_mesh_file

    request = resolve_mesh_file(request, args.object, args.request)
    check_fingers(request)
    plan = run_plan(request, get_settings().cache_dir, build_parameters(), progress_line)
    text = plan.model_dump_json(indent=2)
    if args.out:
        write_atomic(Path(args.out), (text + "\n").encode())
    else:
        print(text)
    if args.scene:
        from service.scene import scene_glb

        write_atomic(Path(args.scene), scene_glb(request, plan))
    if plan.status in FAILED_PLAN_STATUSES:
        print(f"grasp-society: plan {plan.status}: {plan.message}", file=sys.stderr)
        return EXIT_PLAN_FAILED
    return 0

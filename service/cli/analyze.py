"""``grasp-society analyze``: evaluate a given grasp."""

from __future__ import annotations

import argparse
from typing import Any

from service.cli.common import load_request


def add(sub: Any) -> None:
    p = sub.add_parser(
        "analyze",
        help="evaluate a given grasp (JSON request) and print JSON",
        description="Evaluate a given grasp. Example: grasp-society analyze "
        "examples/analysis_utah_hand.json",
    )
    p.add_argument("request", help="analysis request file (see examples/analysis_*.json)")
    p.add_argument("--json", action="store_true", help="errors as JSON on stderr")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from schemas.analysis import AnalysisRequest
    from service.planning import run_analysis

    request = load_request(args.request, AnalysisRequest)
    print(run_analysis(request).model_dump_json(indent=2))
    return 0

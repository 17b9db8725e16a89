"""``grasp-society serve``: the REST service (FastAPI on uvicorn)."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add(sub: Any) -> None:
    p = sub.add_parser(
        "serve",
        help="run the REST service (FastAPI on uvicorn)",
        description="Run the REST service. Example: grasp-society serve --port 8000 "
        "(OpenAPI docs at http://127.0.0.1:8000/docs).",
    )
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument(
        "--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"]
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from service.app import create_app

    print(
        f"grasp-society: serving on http://{args.host}:{args.port} (OpenAPI at /docs)",
        file=sys.stderr,
    )
    uvicorn.run(create_app(), host=args.host, port=args.port, log_level=args.log_level)
    return 0

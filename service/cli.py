"""The ``grasp-society`` command line."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, ValidationError

from robot_models.errors import RobotModelError
from robot_models.hand import Hand
from robot_models.registry import arm_entries, hand_entries, hand_spec, load_arm, load_hand
from robot_models.workspace import BuildParameters, load_or_build
from service.errors import InvalidRequestError
from service.examples import EXAMPLE_PLANS, MissingExamplesError, examples_dir
from service.settings import get_settings
from solvers.errors import SolversError

M = TypeVar("M", bound=BaseModel)


# A plan that ends in one of these is written out, and the command exits with 1.
FAILED_PLAN_STATUSES = ("unreachable", "infeasible", "deadline")


class UsageError(Exception):
    """Bad input on the command line: one line on stderr, exit code 2."""


def _models(args: argparse.Namespace) -> int:
    rows: list[dict[str, object]] = []
    lines: list[str] = []
    for name, entry in sorted(hand_entries().items()):
        spec = hand_spec(name)
        row: dict[str, object] = {
            "kind": "hand",
            "name": name,
            "source": entry.source,
            "available": entry.available,
            "fingers": list(spec.finger_names),
            "description": spec.description,
        }
        if entry.available:
            row["dof"] = {f.name: f.dof for f in load_hand(name).fingers.values()}
        rows.append(row)
        lines.append(
            _line("hand", name, entry.source, ", ".join(spec.finger_names), entry.available)
        )
    for name, entry in sorted(arm_entries().items()):
        row = {
            "kind": "arm",
            "name": name,
            "source": entry.source,
            "available": entry.available,
            "description": entry.spec.description,
        }
        dof = load_arm(name).dof if entry.available else None
        if dof is not None:
            row["dof"] = dof
        rows.append(row)
        lines.append(_line("arm", name, entry.source, f"{dof or '?'} dof", entry.available))
    print(json.dumps(rows, indent=2) if args.json else "\n".join(lines))
    if args.workspace:
        _workspace(args.workspace)
    return 0


def _line(kind: str, name: str, source: str, detail: str, available: bool) -> str:
    missing = "" if available else "  (not installed: needs example-robot-data)"
    return f"{kind:5} {name:10} {source:19} {detail}{missing}"


def _workspace(names: Sequence[str]) -> None:
    settings = get_settings()
    params = BuildParameters(
        resolution=settings.workspace_resolution, samples=settings.workspace_samples
    )
    unknown = [n for n in names if n not in hand_entries()]
    if unknown:
        raise UsageError(f"unknown hand {unknown[0]!r}; hands: {', '.join(sorted(hand_entries()))}")
    for name in names:
        hand: Hand = load_hand(name)
        for finger in hand.finger_names:
            t0 = time.perf_counter()

            def show(frac: float, msg: str, name: str = name, finger: str = finger) -> None:
                print(
                    f"\r  {name}/{finger}: {100 * frac:3.0f}% {msg:<40}",
                    end="",
                    file=sys.stderr,
                    flush=True,
                )

            model = load_or_build(hand, finger, settings.cache_dir, params, progress=show)
            print("", file=sys.stderr)
            print(
                f"workspace {name}/{finger}: {len(model.bins)} bins, built in "
                f"{model.build_time_s:.2f} s, loaded in {time.perf_counter() - t0:.2f} s "
                f"(cache {settings.cache_dir})"
            )


def _read_json(path: str) -> object:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise UsageError(f"{path} is not JSON: {exc}") from exc


def _validation_message(exc: ValidationError) -> str:
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "(body)"
    more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
    return f"invalid request: {where}: {first['msg']}{more}"


def _load_request(path: str, model: type[M]) -> M:
    """The request file validated as ``model``; a UsageError naming the field otherwise."""
    data = _read_json(path)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise UsageError(_validation_message(exc)) from exc


def _analyze(args: argparse.Namespace) -> int:
    from schemas.analysis import AnalysisRequest
    from service.planning import run_analysis

    request = _load_request(args.request, AnalysisRequest)
    print(run_analysis(request).model_dump_json(indent=2))
    return 0


def _progress_line(frac: float, msg: str) -> None:
    """A one-line progress display on stderr (workspace builds)."""
    end = "\n" if frac >= 1.0 else ""
    print(
        f"\r  workspace model: {100 * frac:3.0f}% {msg:<45}", end=end, file=sys.stderr, flush=True
    )


def _plan(args: argparse.Namespace) -> int:
    from schemas.plan import PlanRequest
    from service.planning import check_fingers, run_plan

    request = _load_request(args.request, PlanRequest)
    check_fingers(request)
    settings = get_settings()
    params = BuildParameters(
        resolution=settings.workspace_resolution, samples=settings.workspace_samples
    )
    plan = run_plan(request, settings.cache_dir, params, _progress_line)
    text = plan.model_dump_json(indent=2)
    if args.out:
        out = Path(args.out)
        tmp = out.with_name(out.name + ".tmp")
        try:
            tmp.write_text(text + "\n", encoding="utf-8")
            tmp.replace(out)  # nothing half-written is left at OUT
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise UsageError(f"cannot write {out}: {exc.strerror}") from exc
    else:
        print(text)
    if plan.status in FAILED_PLAN_STATUSES:
        print(f"grasp-society: plan {plan.status}: {plan.message}", file=sys.stderr)
        return 1
    return 0


def _figures(args: argparse.Namespace) -> int:
    """Plan each example; write its figure <name>.png and summary <name>.json into --out."""
    from schemas.plan import PlanRequest
    from service.figures import render, summary_json
    from service.planning import run_plan

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = get_settings()
    params = BuildParameters(
        resolution=settings.workspace_resolution, samples=settings.workspace_samples
    )
    names = args.only or EXAMPLE_PLANS
    for name in names:
        if not (examples_dir() / f"{name}.json").is_file():
            raise UsageError(f"no example {name!r}; examples: {', '.join(EXAMPLE_PLANS)}")
    for k, name in enumerate(names, start=1):
        path = examples_dir() / f"{name}.json"
        print(f"[{k}/{len(names)}] {name}: planning", file=sys.stderr, flush=True)
        req = PlanRequest.model_validate_json(path.read_text(encoding="utf-8"))
        plan = run_plan(req, settings.cache_dir, params, _progress_line)
        files = {"png": render(req, plan, name), "json": summary_json(name, plan, params)}
        for ext, content in files.items():
            target = out / f"{name}.{ext}"
            tmp = target.with_name(target.name + ".tmp")
            tmp.write_bytes(content)
            tmp.replace(target)
        print(
            f"{out / name}.png, .json: {plan.status}, task error {plan.metrics.task_error:.4g}, "
            f"rank {plan.metrics.wrench_rank}, {plan.solver.total_time_s:.2f} s"
        )
    return 0


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from service.app import create_app

    print(
        f"grasp-society: serving on http://{args.host}:{args.port} (OpenAPI at /docs)",
        file=sys.stderr,
    )
    uvicorn.run(create_app(), host=args.host, port=args.port, log_level=args.log_level)
    return 0


def _compare_solvers(args: argparse.Namespace) -> int:
    from service.solver_comparison import run

    print(
        f"comparing solvers ({'quick' if args.quick else 'full'} run) into {args.out}",
        file=sys.stderr,
        flush=True,
    )
    print(run(Path(args.out), args.quick).read_text())
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="grasp-society",
        description="Grasp planning after Grupen & Henderson's Manipulation Society.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("serve", help="run the REST service (FastAPI on uvicorn)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument(
        "--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"]
    )
    p.set_defaults(run=_serve)
    p = sub.add_parser("models", help="list the bundled and installed hands and arms")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument(
        "--workspace",
        nargs="+",
        metavar="HAND",
        help="also build (or load from the cache) the hands' workspace models",
    )
    p.set_defaults(run=_models)
    p = sub.add_parser("plan", help="synthesize a grasp (JSON plan request) and print the plan")
    p.add_argument("request", help="plan request file (see examples/fig*.json)")
    p.add_argument("--out", help="write the plan to this file instead of stdout")
    p.set_defaults(run=_plan)
    p = sub.add_parser("figures", help="plan the paper's experiments and draw their figures")
    p.add_argument("--out", default="docs/figures", help="folder for the PNGs and summaries")
    p.add_argument("--only", nargs="+", metavar="EXAMPLE", help="just these examples")
    p.set_defaults(run=_figures)
    p = sub.add_parser(
        "compare-solvers", help="time every installed solver on the planner's subproblems"
    )
    p.add_argument("--out", default="out/solvers", help="folder for results.md/.json, plots")
    p.add_argument("--quick", action="store_true", help="a small run, under a minute")
    p.set_defaults(run=_compare_solvers)
    p = sub.add_parser("analyze", help="evaluate a given grasp (JSON request) and print JSON")
    p.add_argument("request", help="analysis request file (see examples/analysis_*.json)")
    p.set_defaults(run=_analyze)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except (
        UsageError,
        MissingExamplesError,
        InvalidRequestError,
        RobotModelError,
        SolversError,
    ) as exc:
        print(f"grasp-society: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""``grasp-society batch``: plan every request of a JSON Lines file into an output folder
(Parquet rows and a JSON Lines journal of the plans), on local worker processes or Ray,
resumable; ``--summary DIR`` prints a folder's dataset summary (docs/batch.md)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from service.cli.common import EXIT_BAD_INPUT, EXIT_PLAN_FAILED, UsageError


def add(sub: Any) -> None:
    p = sub.add_parser(
        "batch",
        help="plan many requests (JSON Lines) into a folder, resumably, on every core or Ray",
        description="Plan every request of REQUESTS.jsonl (one plan request per line, or a "
        "generator line {'generate': {...}}) into --out DIR: results/*.parquet, plans.jsonl, "
        "failures.jsonl. A second run skips what is done and retries what failed. Example: "
        "grasp-society batch requests.jsonl --out grasps/ --workers 4. Exit code 1 when a "
        "plan failed or a line was rejected, 2 on bad input (under --strict, any bad line).",
    )
    p.add_argument("requests", nargs="?", help="JSON Lines file of plan requests")
    p.add_argument("--out", help="output folder (created; resumed when it exists)")
    p.add_argument("--summary", metavar="DIR", help="print the dataset summary of DIR")
    p.add_argument("--workers", type=int, help="worker processes (default: every core)")
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run on Ray: 'local' (a private Ray here), 'auto' (the running cluster) or an "
        "address; needs pip install 'grasp-society[ray]'",
    )
    p.add_argument("--strict", action="store_true", help="stop at the first malformed line")
    p.add_argument(
        "--deadline",
        type=float,
        metavar="S",
        help="kill a plan's worker past S seconds (default: the request's deadline_s + 5, + 30 "
        "with --simulate)",
    )
    p.add_argument(
        "--simulate",
        action="store_true",
        help="also execute each plan in physics (MuJoCo): results/ keeps only the plans that "
        "held, plans.jsonl every plan with its simulation",
    )
    p.add_argument("--json", action="store_true", help="the report (or summary) as JSON")
    p.set_defaults(run=run)


class _Bar:
    """A progress bar with rate and ETA on a terminal; nothing otherwise."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self._last = 0.0

    def __call__(self, p: Any) -> None:
        now = time.monotonic()
        if not self.tty or (now - self._last < 0.2 and p.finished < p.todo):
            return
        self._last = now
        elapsed = max(now - p.started, 1e-9)
        rate = p.finished / elapsed
        eta = (p.todo - p.finished) / rate if rate > 0 else float("nan")
        width = 30
        fill = int(width * p.finished / p.todo) if p.todo else width
        bar = "#" * fill + "-" * (width - fill)
        eta_text = "?" if eta != eta else f"{eta:.0f} s"
        print(
            f"\r[{bar}] {p.finished}/{p.todo} ({p.failed} failed) {rate:.2f} plans/s, "
            f"ETA {eta_text}   ",
            end="\n" if p.finished >= p.todo else "",
            file=sys.stderr,
            flush=True,
        )


def _say(text: str) -> None:
    print(("\n" if sys.stderr.isatty() else "") + f"grasp-society: {text}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    if args.summary:
        return _summary(args)
    if not args.requests or not args.out:
        raise UsageError("batch needs REQUESTS.jsonl and --out DIR (or --summary DIR)")
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be at least 1")
    if args.deadline is not None and not args.deadline > 0:
        raise UsageError("--deadline must be positive")
    from service.batch import RunnerConfig, run_batch
    from service.batch.output import FolderBusyError
    from service.batch.run import BadInputError
    from service.settings import get_settings, uploads_folder

    path = Path(args.requests)
    if not path.is_file():
        raise UsageError(f"cannot read {path}: no such file")
    s = get_settings()
    config = RunnerConfig(
        str(s.cache_dir),
        s.workspace_samples,
        s.workspace_resolution,
        str(uploads_folder(s)),
        simulate=args.simulate,
    )
    try:
        report = run_batch(
            path,
            Path(args.out),
            lambda: _engine(args, config),
            config,
            strict=args.strict,
            deadline_s=args.deadline,
            progress=_Bar(),
            say=_say,
        )
    except (BadInputError, FolderBusyError) as exc:
        raise UsageError(str(exc)) from exc
    if args.json:
        import json
        from dataclasses import asdict

        print(json.dumps(asdict(report), indent=2))
    else:
        print(
            f"{report.tasks} requests: {report.already_done} done before, {report.planned} "
            f"planned, {report.failed} failed, {len(report.rejected)} lines rejected, "
            f"{report.duplicates} duplicates; {report.seconds:.1f} s -> {args.out}"
        )
    return EXIT_PLAN_FAILED if report.failed or report.rejected else 0


def _engine(args: argparse.Namespace, config: Any) -> Any:
    if args.ray:
        from service.batch.ray_engine import RayEngine, RayUnavailableError

        try:
            return RayEngine(config, args.ray, args.workers)
        except RayUnavailableError as exc:
            raise UsageError(str(exc)) from exc
    from service.batch import LocalEngine

    return LocalEngine(config, args.workers)


def _summary(args: argparse.Namespace) -> int:
    from service.batch.summary import summarize, summary_text

    try:
        s = summarize(Path(args.summary))
    except FileNotFoundError as exc:
        print(f"grasp-society: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(s.to_json() if args.json else summary_text(s))
    return 0

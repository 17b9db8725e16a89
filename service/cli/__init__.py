"""The ``grasp-society`` command line: one module per command, each with ``add(sub)``.

Exit codes: 0 done; 1 a plan that failed its task (unreachable, infeasible, past its
deadline: the plan is still written); 2 bad input (a file, a request, a name); 3 an internal
error (a bug: reported with the traceback's last line). Nothing heavy is imported before a
command runs, so ``--help`` and ``--version`` answer at once.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from importlib.metadata import version

from service.cli import analyze, batch, compare, figures, models, plan, serve, simulate
from service.cli.common import EXIT_BAD_INPUT, EXIT_INTERNAL, bad_input_errors, report_error

COMMANDS = (serve, models, plan, figures, compare, analyze, batch, simulate)

EPILOG = """examples:
  grasp-society plan examples/fig7_four_fingers.json --out plan.json
  grasp-society serve --port 8000
  grasp-society models

exit codes: 0 done, 1 the plan failed its task, 2 bad input, 3 internal error"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="grasp-society",
        description="Grasp planning after Grupen & Henderson's Manipulation Society.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=version("grasp-society"))
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args))
    except bad_input_errors() as exc:
        report_error(args, exc)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("grasp-society: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line, not a stack trace, and its own exit code
        report_error(args, exc, internal=True)
        return EXIT_INTERNAL


__all__ = ["COMMANDS", "build_parser", "main"]

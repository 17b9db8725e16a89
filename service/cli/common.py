"""What the commands share: bad input as UsageError (exit 2), requests read and validated
from files, atomic writes, the workspace build parameters, progress lines on a terminal."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from pydantic import BaseModel, ValidationError

    from robot_models.workspace import BuildParameters

M = TypeVar("M", bound="BaseModel")

EXIT_PLAN_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3


class UsageError(Exception):
    """Bad input on the command line: one line on stderr, exit code 2."""


def bad_input_errors() -> tuple[type[Exception], ...]:
    """The exceptions that mean bad input (exit 2), imported when a command has failed."""
    from robot_models.errors import RobotModelError
    from service.errors import InvalidRequestError
    from service.examples import MissingExamplesError
    from solvers.errors import SolversError

    return (UsageError, MissingExamplesError, InvalidRequestError, RobotModelError, SolversError)


def report_error(args: argparse.Namespace, exc: BaseException, internal: bool = False) -> None:
    """One line on stderr (a JSON object with ``--json``)."""
    kind = "internal" if internal else "bad_input"
    text = f"{type(exc).__name__}: {exc}" if internal else str(exc)
    if getattr(args, "json", False):
        print(json.dumps({"error": kind, "detail": text}), file=sys.stderr)
    else:
        prefix = "internal error" if internal else "error"
        print(f"grasp-society: {prefix}: {text}", file=sys.stderr)


def read_json(path: str) -> Any:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise UsageError(f"{path} is not JSON: {exc}") from exc


def validation_message(exc: ValidationError) -> str:
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "(body)"
    more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
    return f"invalid request: {where}: {first['msg']}{more}"


def load_request(path: str, model: type[M]) -> M:
    """The request file validated as ``model``; a UsageError naming the field otherwise."""
    from pydantic import ValidationError

    data = read_json(path)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise UsageError(validation_message(exc)) from exc


def write_atomic(target: Path, content: bytes) -> None:
    """``content`` at ``target`` whole or not at all (a temporary file, then a rename)."""
    tmp = target.with_name(target.name + ".tmp")
    try:
        tmp.write_bytes(content)
        tmp.replace(target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise UsageError(f"cannot write {target}: {exc.strerror}") from exc


def build_parameters() -> BuildParameters:
    """The workspace build parameters of the settings (the environment's)."""
    from robot_models.workspace import BuildParameters
    from service.settings import get_settings

    s = get_settings()
    return BuildParameters(resolution=s.workspace_resolution, samples=s.workspace_samples)


def progress_line(frac: float, msg: str) -> None:
    """A one-line progress display of workspace builds on stderr, on a terminal only (a
    log gets one line when a build ends)."""
    if sys.stderr.isatty():
        end = "\n" if frac >= 1.0 else ""
        print(f"\r  workspace model: {100 * frac:3.0f}% {msg:<45}", end=end, file=sys.stderr)
        sys.stderr.flush()
    elif frac >= 1.0:
        print(f"  workspace model: {msg}", file=sys.stderr, flush=True)

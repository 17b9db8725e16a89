"""The batch's input: a JSON Lines file, one plan request per line, or on a line a generator
spec that expands to objects x hands x poses x seeds. Every request is validated here and
keyed by its plan id (the hash of its canonical JSON, as ``grasp-society plan`` and the
server key it), so the same request is the same task wherever and whenever it runs.

A line that is not JSON, or not a valid request, is a ``BadLine`` with its line number.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from schemas.plan import PlanRequest

MAX_EXPANSION = 1_000_000  # requests one generator line may give


def plan_id(request_json: str, identity: str = "") -> str:
    """``service.planning.plan_id`` (the same hash, tested to agree), without importing the
    planner into the process that only reads the input."""
    text = request_json if not identity else f"{request_json}\n{identity}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _identity(req: PlanRequest) -> str:
    """``service.planning.model_identity``: a stored mesh's content, the mesh registry
    imported only for a request that names one."""
    if getattr(req.object, "name", None) is None:
        return ""
    from service.planning import model_identity

    return model_identity(req)


@dataclass(frozen=True)
class Task:
    """One plan to run: its id, where it came from (line, and index within a generator
    line), and the canonical request JSON the worker plans."""

    plan_id: str
    line: int
    index: int
    request_json: str
    deadline_s: float  # the request's own options.deadline_s [s]


@dataclass(frozen=True)
class BadLine:
    line: int
    message: str


def _validation_message(exc: ValidationError) -> str:
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "(request)"
    return f"{where}: {first['msg']}"


def task_of(doc: Any, line: int, index: int = 0) -> Task:
    """The task of one request document (a ValidationError when it is not a request)."""
    req = PlanRequest.model_validate(doc)
    text = req.model_dump_json()
    return Task(plan_id(text, _identity(req)), line, index, text, req.options.deadline_s)


def _merge(base: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in patch.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _list(spec: dict[str, Any], key: str) -> list[Any]:
    value = spec.get(key)
    if value is None:
        return [None]
    if not isinstance(value, list) or not value:
        raise ValueError(f"generate.{key} must be a non-empty list")
    return value


def expand(spec: Any) -> Iterator[dict[str, Any]]:
    """The requests of a generator spec ``{"generate": {"base": {...}, "objects": [...],
    "hands": [{"hand": ..., "fingers": [...]}], "poses": [pose, ...], "seeds": [...]}}``:
    every combination, in that order (objects outermost, seeds innermost); a pose replaces
    the object's pose, a seed sets ``options.seed``. A ValueError when the spec is malformed."""
    if not isinstance(spec, dict) or set(spec) != {"generate"}:
        raise ValueError("a generator line is exactly {'generate': {...}}")
    g = spec["generate"]
    allowed = {"base", "objects", "hands", "poses", "seeds"}
    if not isinstance(g, dict) or not set(g) <= allowed:
        raise ValueError(f"generate takes only {sorted(allowed)}")
    base = g.get("base", {})
    if not isinstance(base, dict):
        raise ValueError("generate.base must be an object (a partial plan request)")
    axes = [_list(g, k) for k in ("objects", "hands", "poses", "seeds")]
    count = 1
    for axis in axes:
        count *= len(axis)
    if count > MAX_EXPANSION:
        raise ValueError(f"generate gives {count} requests, more than {MAX_EXPANSION}")
    for obj, hand, pose, seed in itertools.product(*axes):
        doc = dict(base)
        if obj is not None:
            doc["object"] = obj
        if hand is not None:
            if not isinstance(hand, dict):
                raise ValueError("each of generate.hands is {'hand': ..., 'fingers': [...]}")
            doc = _merge(doc, hand)
        if pose is not None:
            doc["object"] = {**doc.get("object", {"type": "cylinder"}), "pose": pose}
        if seed is not None:
            doc = _merge(doc, {"options": {"seed": seed}})
        yield doc


def read_tasks(path: Path) -> Iterator[Task | BadLine]:
    """Every line's task (or tasks, for a generator line) or its BadLine, in file order;
    blank lines are skipped. An OSError when the file cannot be read."""
    with path.open(encoding="utf-8", errors="replace") as fh:
        for number, text in enumerate(fh, start=1):
            if not text.strip():
                continue
            try:
                doc = json.loads(text)
            except json.JSONDecodeError as exc:
                yield BadLine(number, f"not JSON: {exc.msg} (column {exc.colno})")
                continue
            if isinstance(doc, dict) and "generate" in doc:
                yield from _expanded(doc, number)
                continue
            try:
                yield task_of(doc, number)
            except ValidationError as exc:
                yield BadLine(number, f"invalid request: {_validation_message(exc)}")


def _expanded(doc: dict[str, Any], number: int) -> Iterator[Task | BadLine]:
    """A generator line's tasks, streamed; a malformed spec or generated request is one
    BadLine for the line (the tasks before it stand)."""
    k = 0
    try:
        for k, d in enumerate(expand(doc)):
            yield task_of(d, number, k)
    except ValidationError as exc:  # before ValueError: pydantic's is one
        yield BadLine(number, f"invalid request (generated #{k}): {_validation_message(exc)}")
    except ValueError as exc:
        yield BadLine(number, f"invalid generator: {exc}")

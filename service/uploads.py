"""Hand uploads: screened, bounded and built off the event loop, then stored; and removed.

An upload goes through, in order (each refusal a problem naming what was wrong):
the URDF's size (413); its text (UTF-8), the spec (``HandUpload``, 422 with the field); the
name (409 when taken, ignoring case); the quota (409); the URDF tree with defusedxml: no DTD
or entities, no meshes, and the hand's limits before any model is built (422 naming the
limit); then the hand is built in a worker process under a memory and a time limit
(``service.uploads_worker``, 422 when it cannot be used). One upload builds at a time; past
``waiting`` queued behind it, 503 with Retry-After. Accepted files are written atomically,
the spec last (the registry lists a hand once its spec is there).
"""

from __future__ import annotations

import asyncio
import json
import multiprocessing as mp
import shutil
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from robot_models.hand_limits import check_hand_tree
from robot_models.registry import arm_entries, hand_entries, refresh
from robot_models.spec import HandSpec, parse_spec
from robot_models.urdf import check_mesh_references, screen_urdf
from schemas.service import FingerInfo, HandInfo, HandUpload
from service.limits import UploadLimits
from service.problems import ProblemError
from service.uploads_worker import Built, Refused, build_worker
from service.worker_task import run_in_worker

_lock: asyncio.Lock | None = None
_waiting = 0


def _slot() -> asyncio.Lock:
    global _lock
    if _lock is None:
        _lock = asyncio.Lock()
    return _lock


def parse_upload_spec(text: str) -> HandUpload:
    """The spec form field as a HandUpload; a 422 naming the field otherwise (nesting too
    deep for the JSON parser is one too, never a RecursionError)."""
    try:
        return HandUpload.model_validate_json(text)
    except ValidationError as exc:
        raise RequestValidationError(
            [{**e, "loc": ("body", "spec", *e["loc"])} for e in exc.errors()]
        ) from None


def _taken(name: str) -> str | None:
    """The existing model whose name equals ``name`` ignoring case, if any."""
    folded = name.casefold()
    for existing in (*hand_entries(), *arm_entries()):
        if existing.casefold() == folded:
            return existing
    return None


def check_quota(folder: Path, incoming: int, limits: UploadLimits) -> None:
    """The count and the bytes of the uploaded hands (their folders too, not the one
    being extracted), with ``incoming`` more bytes."""
    specs = list(folder.glob("*.json")) if folder.is_dir() else []
    files = (p for p in folder.rglob("*") if not p.relative_to(folder).parts[0].startswith("."))
    used = sum(p.stat().st_size for p in files if p.is_file()) if specs else 0
    if len(specs) >= limits.hands:
        raise ProblemError(
            409,
            "Upload quota reached",
            f"{len(specs)} uploaded hands, at most {limits.hands}: delete one first",
            "/problems/upload-quota",
        )
    if used + incoming > limits.disk_bytes:
        raise ProblemError(
            409,
            "Upload quota reached",
            f"uploaded hands would take {used + incoming} bytes, at most {limits.disk_bytes}",
            "/problems/upload-quota",
        )


def screen(
    text: str, mapping: dict[str, Any], folder: Path, limits: UploadLimits, meshes: bool = False
) -> HandSpec:
    """The URDF tree and the spec, checked without building anything (RobotModelError:
    422); the hand's spec. Mesh geometry only with ``meshes`` (an archive brings the files;
    service.hand_archives checks where the references point)."""
    root = screen_urdf(text, limits.urdf_bytes)  # DTDs, entities: refused
    if not meshes:
        check_mesh_references(root)
    if not meshes and root.find(".//mesh") is not None:
        raise ProblemError(
            422,
            "Invalid URDF",
            "mesh geometry is not supported in an upload "
            "(no mesh files come with it): use boxes, cylinders, spheres",
        )
    spec = parse_spec(mapping, source_dir=folder)
    if not isinstance(spec, HandSpec):  # the kind is "hand" (HandUpload)
        raise ProblemError(422, "Invalid spec", "the spec is not a hand's")
    check_hand_tree(root, spec, limits.hand)
    return spec


def _died(exitcode: int | None, limits: UploadLimits) -> ProblemError:
    return ProblemError(
        422,
        "Hand too large",
        f"building the hand stopped its worker (exit code {exitcode}): it needs more than "
        f"{limits.build_memory_bytes // 2**20} MiB or {limits.build_seconds:g} s",
        "/problems/model-limit",
    )


def _too_slow(limits: UploadLimits) -> ProblemError:
    return ProblemError(
        422,
        "Hand too large",
        f"building the hand takes more than {limits.build_seconds:g} s",
        "/problems/model-limit",
    )


async def build(text: str, mapping: dict[str, Any], limits: UploadLimits) -> Built:
    """Build the hand in a worker process under the limits, awaited off the event loop."""
    reply = await run_in_worker(
        mp.get_context("forkserver"),
        build_worker,
        (text, mapping, limits.build_memory_bytes, limits.build_seconds),
        timeout_s=limits.build_seconds + 1.0,
        on_death=lambda exitcode: _died(exitcode, limits),
        on_timeout=lambda: _too_slow(limits),
    )
    if isinstance(reply, Refused):
        raise ProblemError(422, "Invalid hand", reply.detail, "/problems/invalid-model-input")
    if not isinstance(reply, Built):
        raise ProblemError(422, "Invalid hand", "the build worker answered nonsense")
    return reply


def write_atomically(path: Path, data: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(data, encoding="utf-8")
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def hand_info(spec: HandSpec, built: Built) -> HandInfo:
    return HandInfo(
        name=spec.name,
        source="uploaded",
        available=True,
        description=spec.description,
        palm_frame=spec.palm_frame,
        force_limit=spec.force_limit,
        fingers=[
            FingerInfo(
                name=f.name, tip_frame=f.tip_frame, tip_radius=f.tip_radius, joints=list(f.joints)
            )
            for f in built.fingers
        ],
    )


def _check_name(name: str) -> None:
    taken = _taken(name)
    if taken is not None:
        raise ProblemError(
            409, "Name taken", f"a model named {taken!r} exists already", "/problems/name-taken"
        )


@asynccontextmanager
async def upload_slot(name: str, limits: UploadLimits) -> AsyncIterator[None]:
    """The one upload building: 409 when ``name`` is taken (before and after the wait),
    503 with Retry-After past ``limits.waiting`` queued."""
    global _waiting
    _check_name(name)
    if _waiting >= limits.waiting:
        raise ProblemError(
            503,
            "Uploads busy",
            f"{_waiting} uploads are waiting to be built; try again shortly",
            "/problems/uploads-busy",
            headers={"Retry-After": str(max(1, round(limits.build_seconds)))},
        )
    _waiting += 1
    try:
        await _slot().acquire()
    finally:
        _waiting -= 1
    try:
        _check_name(name)  # again: an upload ahead in the queue may have taken it
        yield
    finally:
        _slot().release()


async def upload(
    text: str, upload_spec: HandUpload, folder: Path, limits: UploadLimits
) -> HandInfo:
    """Screen, build and store an uploaded hand (the steps in the module's docstring)."""
    name = upload_spec.name
    mapping = {**upload_spec.model_dump(), "urdf": f"{name}.urdf"}
    spec_json = json.dumps(mapping)
    incoming = len(text.encode("utf-8")) + len(spec_json.encode("utf-8"))
    async with upload_slot(name, limits):
        check_quota(folder, incoming, limits)
        spec = await run_in_threadpool(screen, text, mapping, folder, limits)
        built = await build(text, mapping, limits)
        folder.mkdir(parents=True, exist_ok=True)
        write_atomically(folder / f"{name}.urdf", text)
        write_atomically(folder / f"{name}.json", spec_json)  # the spec last
        refresh()
    return hand_info(spec, built)


async def remove(name: str, folder: Path) -> None:
    """Delete an uploaded hand (404 unknown, 409 bundled): the spec first (it is no longer
    listed), then its URDF."""
    entry = hand_entries().get(name)
    if entry is None:
        raise ProblemError(404, "No such hand", f"no hand {name!r}")
    if entry.source != "uploaded":
        raise ProblemError(
            409,
            "Hand is bundled",
            f"{name!r} is a {entry.source} hand, part of the installation: only uploaded "
            "hands can be deleted",
            "/problems/bundled-model",
        )
    where = entry.spec.source_dir or folder
    parts = Path(entry.spec.urdf).parts
    async with _slot():
        (where / f"{name}.json").unlink(missing_ok=True)
        if len(parts) > 1 and parts[0] == name:  # an archive's folder
            await run_in_threadpool(shutil.rmtree, where / name, True)
        else:
            (where / entry.spec.urdf).unlink(missing_ok=True)
        refresh()

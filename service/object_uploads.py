"""Object mesh uploads: screened, loaded in a worker process under limits, then stored; and
removed (``POST``/``DELETE /v1/models/objects``).

An upload goes through, in order (each refusal a problem naming what was wrong): the file's
size (413); the spec (``ObjectUpload``, 422 with the field); the file's type by its content
(422); the name (409 when an object of that name exists, ignoring case); the quota (409);
then the mesh is loaded, checked, repaired and centred (``robot_models.mesh_loading``) in a
worker process under a memory and a time limit (422 saying why it cannot be used). One
upload loads at a time; past ``waiting`` queued behind it, 503 with Retry-After. Accepted
files are written atomically into ``<uploads>/objects/``, the spec last (an object is
known once its spec is there).
"""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import sys
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from robot_models.mesh_loading import LoadedMesh, MeshError, MeshLimits, detect_type
from robot_models.object_registry import (
    OBJECTS_SUBDIR,
    ObjectSpec,
    StoredObject,
    forget,
    object_specs,
)
from schemas.object_models import ObjectInfo, ObjectUpload
from service.problems import ProblemError
from service.worker_task import run_in_worker

UPLOAD_MESH = MeshLimits(max_bytes=8_000_000, max_vertices=100_000, max_faces=100_000)


@dataclass(frozen=True)
class ObjectLimits:
    """What ``POST /v1/models/objects`` takes (the request body limit comes first)."""

    mesh: MeshLimits = UPLOAD_MESH
    objects: int = 32
    disk_bytes: int = 64_000_000
    load_seconds: float = 20.0  # [s]
    load_memory_bytes: int = 1024 * 2**20
    waiting: int = 4


@dataclass(frozen=True)
class Summary:
    """What the worker found (the mesh itself stays there)."""

    file_type: str
    vertices: int
    faces: int
    bodies: int
    volume: float
    extents: tuple[float, ...]
    centre: tuple[float, ...]
    repairs: tuple[str, ...]


@dataclass(frozen=True)
class Refused:
    detail: str


def summary(mesh: LoadedMesh) -> Summary:
    return Summary(
        mesh.file_type,
        len(mesh.vertices),
        len(mesh.faces),
        mesh.bodies,
        mesh.volume,
        tuple(float(x) for x in mesh.extents),
        tuple(float(x) for x in mesh.centre),
        mesh.repairs,
    )


def load_worker(
    conn: Connection, data: bytes, scale: float, hull: bool, limits: ObjectLimits
) -> None:
    """Load the mesh under the limits and send its Summary or Refused; exit."""
    reply: Summary | Refused
    try:
        from robot_models.mesh_loading import load_mesh
        from service.uploads_worker import limit_resources

        limit_resources(limits.load_memory_bytes, limits.load_seconds)
        try:
            reply = summary(load_mesh(data, scale, limits.mesh, hull=hull))
        except MeshError as exc:
            reply = Refused(" ".join(str(exc).split())[:500])
    except MemoryError:
        reply = Refused(f"loading the mesh needs more than {limits.load_memory_bytes >> 20} MiB")
    except Exception as exc:  # never raised past the worker: logged, reported plainly
        traceback.print_exception(exc, file=sys.stderr)
        reply = Refused("the mesh could not be loaded (an unexpected error; it was logged)")
    try:
        conn.send(reply)
    finally:
        conn.close()


def _too_much(detail: str) -> ProblemError:
    return ProblemError(422, "Mesh too large", detail, "/problems/model-limit")


async def load_off_loop(data: bytes, scale: float, hull: bool, limits: ObjectLimits) -> Summary:
    """The mesh loaded in a worker process, awaited off the event loop."""
    reply = await run_in_worker(
        mp.get_context("forkserver"),
        load_worker,
        (data, scale, hull, limits),
        timeout_s=limits.load_seconds + 2.0,
        on_death=lambda code: _too_much(f"loading the mesh stopped its worker (exit {code})"),
        on_timeout=lambda: _too_much(f"loading the mesh takes more than {limits.load_seconds:g} s"),
    )
    if isinstance(reply, Refused):
        raise ProblemError(422, "Invalid mesh", reply.detail, "/problems/invalid-model-input")
    if not isinstance(reply, Summary):
        raise ProblemError(422, "Invalid mesh", "the mesh worker answered nonsense")
    return reply


def summary_info(spec: ObjectSpec, found: Summary) -> ObjectInfo:
    """The served form of a just-uploaded object, from its worker's summary."""
    mass = spec.mass
    if mass is None and spec.density is not None:
        mass = spec.density * found.volume
    return ObjectInfo(
        name=spec.name,
        source="uploaded",
        file_type=found.file_type,  # type: ignore[arg-type]  # one of FILE_TYPES
        scale=spec.scale,
        vertices=found.vertices,
        faces=found.faces,
        bodies=found.bodies,
        volume=found.volume,
        extents=list(found.extents),
        centre=list(found.centre),
        mass=mass,
        convex_hull=spec.hull,
        repairs=list(found.repairs),
    )


def object_info(obj: StoredObject) -> ObjectInfo:
    m, spec = obj.mesh, obj.spec
    return ObjectInfo(
        name=spec.name,
        source="uploaded" if obj.source == "uploaded" else "file",
        file_type=m.file_type,  # type: ignore[arg-type]  # one of FILE_TYPES
        scale=spec.scale,
        vertices=len(m.vertices),
        faces=len(m.faces),
        bodies=m.bodies,
        volume=m.volume,
        extents=[float(x) for x in m.extents],
        centre=[float(x) for x in m.centre],
        mass=obj.mass,
        convex_hull=spec.hull,
        repairs=list(m.repairs),
    )


_lock: asyncio.Lock | None = None
_waiting = 0


def _slot() -> asyncio.Lock:
    global _lock
    if _lock is None:
        _lock = asyncio.Lock()
    return _lock


def _check_name(name: str) -> None:
    folded = name.casefold()
    for existing in object_specs():
        if existing.casefold() == folded:
            raise ProblemError(
                409,
                "Name taken",
                f"an object named {existing!r} exists already",
                "/problems/name-taken",
            )


def _check_quota(folder: Path, incoming: int, limits: ObjectLimits) -> None:
    files = [p for p in folder.iterdir() if p.is_file()] if folder.is_dir() else []
    specs = [p for p in files if p.suffix == ".json"]
    used = sum(p.stat().st_size for p in files)
    if len(specs) >= limits.objects or used + incoming > limits.disk_bytes:
        raise ProblemError(
            409,
            "Upload quota reached",
            f"{len(specs)} uploaded objects of {used} bytes; at most {limits.objects} and "
            f"{limits.disk_bytes} bytes: delete one first",
            "/problems/upload-quota",
        )


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


async def upload(
    data: bytes, spec: ObjectUpload, uploads: Path, limits: ObjectLimits
) -> ObjectInfo:
    """Screen, load and store an uploaded mesh (the steps in the module's docstring)."""
    global _waiting
    try:
        kind = detect_type(data)
    except MeshError as exc:
        raise ProblemError(422, "Invalid mesh", str(exc), "/problems/invalid-model-input") from exc
    folder = uploads / OBJECTS_SUBDIR
    _check_name(spec.name)
    if _waiting >= limits.waiting:
        raise ProblemError(
            503,
            "Uploads busy",
            f"{_waiting} uploads are waiting to be loaded; try again shortly",
            "/problems/uploads-busy",
            headers={"Retry-After": str(max(1, round(limits.load_seconds)))},
        )
    _waiting += 1
    try:
        await _slot().acquire()
    finally:
        _waiting -= 1
    try:
        _check_name(spec.name)  # again: an upload ahead in the queue may have taken it
        _check_quota(folder, len(data), limits)
        hull = spec.repair == "convex_hull"
        found = await load_off_loop(data, spec.scale, hull, limits)
        stored = ObjectSpec(
            spec.name, f"{spec.name}.{kind}", spec.scale, spec.mass, spec.density, hull
        )
        folder.mkdir(parents=True, exist_ok=True)
        _write_atomically(folder / stored.file, data)
        _write_atomically(folder / f"{spec.name}.json", stored.to_json().encode())  # last
        forget(spec.name)
    finally:
        _slot().release()
    return summary_info(stored, found)


async def remove(name: str) -> None:
    """Delete an uploaded object (404 unknown, 409 one registered from a file): its spec
    first (it is no longer known), then its mesh."""
    from robot_models.object_registry import object_dirs

    known = object_specs().get(name)
    if known is None:
        raise ProblemError(404, "No such object", f"no object {name!r}")
    spec, source = known
    if source != "uploaded":
        raise ProblemError(409, "Object not uploaded", f"{name!r} was not uploaded")
    async with _slot():
        for folder in object_dirs():
            if (folder / f"{name}.json").is_file():
                (folder / f"{name}.json").unlink(missing_ok=True)
                (folder / spec.file).unlink(missing_ok=True)
        forget(name)

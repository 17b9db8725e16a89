"""Hand uploads as an archive: a URDF with its mesh files (STL, DAE, OBJ).

The steps, after those of every upload (the name, the queue: ``service.uploads``): the
archive read under its caps (``service.hand_archive``); the URDF found (the spec's ``urdf``,
else the archive's only ``.urdf``), at most the URDF limit, screened as a single URDF is
(defusedxml, the hand's limits); every mesh reference resolved inside the archive
(``robot_models.mesh_references``: one leaving it, an absolute path or a URL refused); each
mesh file read and counted (``robot_models.mesh_files``); the URDF and the meshes it names
(nothing else) written into a temporary folder inside the uploads folder, the URDF naming
its meshes relative to itself; the hand built from there in the worker process under its
limits; the quota checked with the bytes written; the folder renamed to ``<name>/`` and
the spec written last. Any refusal removes the temporary folder.
"""

from __future__ import annotations

import json
import secrets
import shutil
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from fastapi.concurrency import run_in_threadpool

from robot_models.errors import ModelLimitError
from robot_models.mesh_files import MeshLimits, check_mesh
from robot_models.mesh_references import (
    archive_member,
    localize,
    mesh_references,
    relative_reference,
    rewrite,
)
from robot_models.registry import refresh
from robot_models.spec import HandSpec
from robot_models.urdf import screen_urdf
from schemas.service import HandInfo, HandUpload
from service import uploads
from service.hand_archive import ArchiveLimits, HandArchive
from service.limits import UploadLimits
from service.problems import ProblemError

ARCHIVE_LIMITS = ArchiveLimits()
MESH_LIMITS = MeshLimits()
INCOMING = ".incoming-"  # the prefix of temporary folders (left out of the quota)


@dataclass(frozen=True)
class Prepared:
    spec: HandSpec
    urdf_xml: str  # meshes by absolute path in the temporary folder, for the build
    mapping: dict[str, Any]  # the spec as stored
    written: int  # [bytes]


def _urdf_member(archive: HandArchive, wanted: str | None) -> str:
    if wanted is not None:
        name = str(PurePosixPath(wanted))
        if name not in archive.sizes:
            raise ProblemError(
                422, "Invalid archive", f"the spec's urdf {wanted[:120]!r} is not in the archive"
            )
        return name
    found = [n for n in archive.sizes if n.lower().endswith(".urdf")]
    if len(found) != 1:
        raise ProblemError(
            422,
            "Invalid archive",
            f"the archive holds {len(found)} .urdf files: name one in the spec's 'urdf'"
            + (f" (one of {sorted(found)[:8]})" if found else ""),
        )
    return found[0]


def _write_new(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("xb") as fh:
        fh.write(data)


def prepare(
    data: bytes, upload_spec: HandUpload, folder: Path, tmp: Path, limits: UploadLimits
) -> Prepared:
    """Read, screen and extract the archive into ``tmp`` (the module's steps up to the
    build); ProblemError or RobotModelError (422) saying what is wrong."""
    archive = HandArchive(data, ARCHIVE_LIMITS)
    member = _urdf_member(archive, upload_spec.urdf)
    if archive.sizes[member] > limits.urdf_bytes:
        raise ProblemError(413, "URDF too large", f"the URDF exceeds {limits.urdf_bytes} bytes")
    try:
        text = archive.read(member).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProblemError(422, "Invalid URDF", "the URDF is not UTF-8 text") from exc
    name = upload_spec.name
    mapping = {**upload_spec.model_dump(), "urdf": f"{name}/{member}"}
    spec = uploads.screen(text, mapping, folder, limits, meshes=True)
    root = screen_urdf(text, limits.urdf_bytes)
    new: dict[str, str] = {}
    meshes: dict[str, str] = {}  # archive member -> reference in the stored URDF
    for ref in mesh_references(root):
        m = archive_member(ref, member, archive.sizes)
        new[ref] = meshes[m] = relative_reference(member, m)
    tmp.mkdir()
    written, faces = 0, 0
    for m in meshes:
        blob = archive.read(m)
        faces += check_mesh(m, blob, MESH_LIMITS).faces
        if faces > MESH_LIMITS.hand_faces:
            raise ModelLimitError(
                f"the hand's meshes have faces {faces}: at most {MESH_LIMITS.hand_faces} "
                "(the limit 'hand_faces')",
                "hand_faces",
                MESH_LIMITS.hand_faces,
            )
        _write_new(tmp / m, blob)
        written += len(blob)
    stored = rewrite(text, new).encode("utf-8")
    _write_new(tmp / member, stored)
    absolute, _, _ = localize(stored.decode("utf-8"), (tmp / member).parent)
    return Prepared(spec, absolute, mapping, written + len(stored))


def _clear_stale(folder: Path, name: str) -> None:
    """Temporary folders a stopped server left, and a hand folder without its spec (not
    listed, so not anyone's hand): removed, under the upload slot."""
    for stale in folder.glob(INCOMING + "*"):
        shutil.rmtree(stale, ignore_errors=True)
    if (folder / name).exists() and not (folder / f"{name}.json").exists():
        shutil.rmtree(folder / name, ignore_errors=True)


async def upload_archive(
    data: bytes, upload_spec: HandUpload, folder: Path, limits: UploadLimits
) -> HandInfo:
    """Screen, extract, build and store a hand archive (the module's steps)."""
    name = upload_spec.name
    async with uploads.upload_slot(name, limits):
        uploads.check_quota(folder, len(data), limits)
        folder.mkdir(parents=True, exist_ok=True)
        await run_in_threadpool(_clear_stale, folder, name)
        tmp = folder / f"{INCOMING}{secrets.token_hex(8)}"
        try:
            ready = await run_in_threadpool(prepare, data, upload_spec, folder, tmp, limits)
            built = await uploads.build(ready.urdf_xml, ready.mapping, limits)
            spec_json = json.dumps(ready.mapping)
            uploads.check_quota(folder, ready.written + len(spec_json), limits)
            tmp.rename(folder / name)  # whole, or not there
            uploads.write_atomically(folder / f"{name}.json", spec_json)  # the spec last
            refresh()
        finally:
            await run_in_threadpool(shutil.rmtree, tmp, True)
    return uploads.hand_info(ready.spec, built)

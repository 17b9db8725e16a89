"""Stored object meshes: upload (multipart: the mesh file and a JSON spec), list, get,
delete (service.object_uploads). A stored mesh is then planned on by name:
``{"type": "mesh", "name": ...}``."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Path, Response, UploadFile
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from robot_models.errors import RobotModelError
from robot_models.object_registry import load_object, object_specs
from schemas.common import Name
from schemas.object_models import ObjectInfo, ObjectUpload
from service import object_uploads
from service.deps import SettingsDep, WriteAccess, run_locked
from service.json_bodies import StrictJSONRoute
from service.problems import PROBLEM_RESPONSES, ProblemError
from service.settings import uploads_folder

router = APIRouter(
    route_class=StrictJSONRoute, prefix="/v1/models", tags=["models"], responses=PROBLEM_RESPONSES
)
ObjectName = Annotated[Name, Path(description="a stored object's name")]
LIMITS = object_uploads.ObjectLimits()


def _info(name: str) -> ObjectInfo:
    try:
        return object_uploads.object_info(load_object(name))
    except RobotModelError as exc:  # stored before a check it now fails, or removed
        raise ProblemError(
            422, "Object unusable", str(exc), "/problems/invalid-model-input"
        ) from exc


def _infos() -> list[ObjectInfo]:
    out = []
    for name in object_specs():
        try:
            out.append(object_uploads.object_info(load_object(name)))
        except RobotModelError:
            continue
    return out


@router.get("/objects", operation_id="list_objects", response_model=list[ObjectInfo])
async def list_objects() -> list[ObjectInfo]:
    return await run_locked(_infos)


@router.get("/objects/{name}", operation_id="get_object", response_model=ObjectInfo)
async def get_object(name: ObjectName) -> ObjectInfo:
    if name not in object_specs():
        known = ", ".join(object_specs()) or "none"
        raise ProblemError(404, "No such object", f"no object {name!r}; known: {known}")
    return await run_locked(_info, name)


@router.post(
    "/objects",
    operation_id="upload_object",
    status_code=201,
    response_model=ObjectInfo,
    dependencies=[WriteAccess],
    responses={503: {"description": "uploads busy (Retry-After)"}},
)
async def upload_object(
    mesh: Annotated[UploadFile, File(description="the mesh: STL, OBJ, PLY or GLB")],
    spec: Annotated[str, Form(max_length=2_000, description="JSON: ObjectUpload")],
    settings: SettingsDep,
) -> ObjectInfo:
    """Store an object mesh (told by content; closed, or its holes closed where safe, or its
    convex hull on request; centred at its centre of mass): then usable by name in plans
    and analyses. Bounded: the file's bytes, vertices and faces, the number and bytes of
    stored objects; loaded in a worker process."""
    limits = LIMITS
    data = await mesh.read(limits.mesh.max_bytes + 1)
    if len(data) > limits.mesh.max_bytes:
        raise ProblemError(
            413, "Mesh too large", f"the mesh file exceeds {limits.mesh.max_bytes} bytes"
        )
    try:
        upload = ObjectUpload.model_validate_json(spec)
    except ValidationError as exc:
        raise RequestValidationError(
            [{**e, "loc": ("body", "spec", *e["loc"])} for e in exc.errors()]
        ) from None
    return await object_uploads.upload(data, upload, uploads_folder(settings), limits)


@router.delete(
    "/objects/{name}",
    operation_id="delete_object",
    status_code=204,
    response_class=Response,
    dependencies=[WriteAccess],
)
async def delete_object(name: ObjectName) -> Response:
    """Remove an uploaded object."""
    await object_uploads.remove(name)
    return Response(status_code=204)

"""The hands and arms the planner knows; hand uploads and their removal (service.uploads)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Path, Response, UploadFile

from robot_models.errors import RobotModelError, UnknownModelError
from robot_models.registry import (
    ModelEntry,
    arm_entries,
    hand_entries,
    hand_spec,
    load_arm,
    load_hand,
)
from schemas.common import Name
from schemas.service import ArmInfo, FingerInfo, HandInfo
from service import hand_archives, uploads
from service.deps import SettingsDep, WriteAccess, run_locked
from service.json_bodies import StrictJSONRoute
from service.limits import upload_limits
from service.problems import PROBLEM_RESPONSES, ProblemError
from service.settings import uploads_folder

router = APIRouter(
    route_class=StrictJSONRoute, prefix="/v1/models", tags=["models"], responses=PROBLEM_RESPONSES
)
HandName = Annotated[Name, Path(description="a hand's name")]


def _hand(name: str, entry: ModelEntry) -> HandInfo:
    spec = hand_spec(name)
    fingers = None
    available = entry.available
    if available:
        try:
            hand = load_hand(name)
        except RobotModelError:  # an upload stored before the checks it now fails
            available = False
        else:
            fingers = [
                FingerInfo(
                    name=f.name,
                    tip_frame=f.spec.tip_frame,
                    tip_radius=f.tip_radius,
                    joints=list(f.joint_names),
                )
                for f in hand.fingers.values()
            ]
    return HandInfo(
        name=name,
        source=entry.source,
        available=available,
        description=spec.description,
        palm_frame=spec.palm_frame,
        force_limit=spec.force_limit,
        fingers=fingers,
    )


def _hands() -> list[HandInfo]:
    return [_hand(n, e) for n, e in sorted(hand_entries().items())]


@router.get("/hands", operation_id="list_hands", response_model=list[HandInfo])
async def list_hands() -> list[HandInfo]:
    return await run_locked(_hands)  # a hand not loaded yet is loaded off the event loop


@router.get("/hands/{name}", operation_id="get_hand", response_model=HandInfo)
async def get_hand(name: HandName) -> HandInfo:
    entry = hand_entries().get(name)
    if entry is None:
        raise ProblemError(
            404, "No such hand", str(UnknownModelError("hand", name, list(hand_entries())))
        )
    return await run_locked(_hand, name, entry)


def _arms() -> list[ArmInfo]:
    out = []
    for name, entry in sorted(arm_entries().items()):
        joints = list(load_arm(name).joint_names) if entry.available else None
        out.append(
            ArmInfo(
                name=name,
                source=entry.source,
                available=entry.available,
                description=entry.spec.description,
                joints=joints,
            )
        )
    return out


@router.get("/arms", operation_id="list_arms", response_model=list[ArmInfo])
async def list_arms() -> list[ArmInfo]:
    return await run_locked(_arms)


@router.post(
    "/hands",
    operation_id="upload_hand",
    status_code=201,
    response_model=HandInfo,
    dependencies=[WriteAccess],
    responses={503: {"description": "uploads busy (Retry-After)"}},
)
async def upload_hand(
    spec: Annotated[str, Form(max_length=20_000, description="the hand spec, JSON (HandUpload)")],
    settings: SettingsDep,
    urdf: Annotated[
        UploadFile | None, File(description="the hand's URDF (primitives only)")
    ] = None,
    archive: Annotated[
        UploadFile | None,
        File(description="or: a zip or tar.gz of the URDF and its STL, DAE or OBJ meshes"),
    ] = None,
) -> HandInfo:
    """Register a hand: a URDF (primitives only) or an archive of a URDF and its meshes
    (``package://`` and relative references resolved inside it), and its spec (fingers,
    tip frames and radii, palm frame; for an archive, ``urdf`` names the URDF when it
    holds more than one); then usable by name in plans. Bounded (service.limits.UploadLimits,
    service.hand_archive.ArchiveLimits): the URDF's size, the archive's size, members and
    inflated bytes, the meshes' sizes and faces, the hand's fingers, joints, links and
    collision shapes, the number and size of uploaded hands; built in a worker process."""
    limits = upload_limits()
    if (urdf is None) == (archive is None):
        raise ProblemError(
            422, "Invalid upload", "send exactly one of the form fields 'urdf' and 'archive'"
        )
    folder = uploads_folder(settings)
    if archive is not None:
        most = hand_archives.ARCHIVE_LIMITS.archive_bytes
        blob = await archive.read(most + 1)
        if len(blob) > most:
            raise ProblemError(413, "Archive too large", f"the archive exceeds {most} bytes")
        upload_spec = uploads.parse_upload_spec(spec)
        return await hand_archives.upload_archive(blob, upload_spec, folder, limits)
    data = await urdf.read(limits.urdf_bytes + 1) if urdf is not None else b""
    if len(data) > limits.urdf_bytes:
        raise ProblemError(413, "URDF too large", f"the URDF exceeds {limits.urdf_bytes} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProblemError(422, "Invalid URDF", "the URDF is not UTF-8 text") from exc
    upload_spec = uploads.parse_upload_spec(spec)
    return await uploads.upload(text, upload_spec, folder, limits)


@router.delete(
    "/hands/{name}",
    operation_id="delete_hand",
    status_code=204,
    response_class=Response,
    dependencies=[WriteAccess],
)
async def delete_hand(name: HandName, settings: SettingsDep) -> Response:
    """Remove an uploaded hand (a bundled one is part of the installation: 409)."""
    await uploads.remove(name, uploads_folder(settings))
    return Response(status_code=204)

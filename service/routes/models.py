"""The hands and arms the planner knows."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, File, Form, UploadFile

from robot_models.errors import UnknownModelError
from robot_models.hand import Hand
from robot_models.registry import (
    ModelEntry,
    arm_entries,
    hand_entries,
    hand_spec,
    load_arm,
    load_hand,
    refresh,
)
from robot_models.spec import HandSpec, parse_spec
from robot_models.urdf import check_mesh_references, screen_urdf
from schemas.service import ArmInfo, FingerInfo, HandInfo
from service.deps import SettingsDep, WriteAccess
from service.problems import PROBLEM_RESPONSES, ProblemError
from service.settings import uploads_folder
from solvers.society.clearance import HandClearance

router = APIRouter(prefix="/v1/models", tags=["models"], responses=PROBLEM_RESPONSES)


def _hand(name: str, entry: ModelEntry) -> HandInfo:
    spec = hand_spec(name)
    fingers = None
    if entry.available:
        hand = load_hand(name)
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
        available=entry.available,
        description=spec.description,
        palm_frame=spec.palm_frame,
        force_limit=spec.force_limit,
        fingers=fingers,
    )


@router.get("/hands", operation_id="list_hands", response_model=list[HandInfo])
async def list_hands() -> list[HandInfo]:
    return [_hand(n, e) for n, e in sorted(hand_entries().items())]


@router.get("/hands/{name}", operation_id="get_hand", response_model=HandInfo)
async def get_hand(name: str) -> HandInfo:
    entry = hand_entries().get(name)
    if entry is None:
        raise ProblemError(
            404, "No such hand", str(UnknownModelError("hand", name, list(hand_entries())))
        )
    return _hand(name, entry)


@router.get("/arms", operation_id="list_arms", response_model=list[ArmInfo])
async def list_arms() -> list[ArmInfo]:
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


MAX_URDF_UPLOAD = 2_000_000  # [bytes]
NAME = re.compile(r"^[a-z][a-z0-9_]{0,31}$")


def _write_atomically(path: Path, data: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(data, encoding="utf-8")
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


@router.post(
    "/hands",
    operation_id="upload_hand",
    status_code=201,
    response_model=HandInfo,
    dependencies=[WriteAccess],
)
async def upload_hand(
    urdf: Annotated[UploadFile, File(description="the hand's URDF")],
    spec: Annotated[str, Form(max_length=20_000, description="the hand spec, JSON")],
    settings: SettingsDep,
) -> HandInfo:
    """Register a hand: a URDF (primitives only: no mesh files come with an upload) and its
    spec (fingers, tip frames and radii, palm frame); then usable by name in plans."""
    data = await urdf.read(MAX_URDF_UPLOAD + 1)
    if len(data) > MAX_URDF_UPLOAD:
        raise ProblemError(413, "URDF too large", f"the URDF exceeds {MAX_URDF_UPLOAD} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProblemError(422, "Invalid URDF", "the URDF is not UTF-8 text") from exc
    root = screen_urdf(text)  # DTDs, entities: refused (422)
    check_mesh_references(root)
    if root.find(".//mesh") is not None:
        raise ProblemError(
            422,
            "Invalid URDF",
            "mesh geometry is not supported in an upload "
            "(no mesh files come with it): use boxes, cylinders, spheres",
        )
    try:
        mapping = json.loads(spec)
    except json.JSONDecodeError as exc:
        raise ProblemError(422, "Invalid spec", f"the spec is not JSON: {exc}") from exc
    if not isinstance(mapping, dict):
        raise ProblemError(422, "Invalid spec", "the spec must be a JSON object")
    name = mapping.get("name")
    if not isinstance(name, str) or not NAME.match(name):
        raise ProblemError(422, "Invalid spec", "spec.name must match [a-z][a-z0-9_]{0,31}")
    if name in hand_entries() or name in arm_entries():
        raise ProblemError(409, "Name taken", f"a model named {name!r} exists already")
    folder = uploads_folder(settings)
    mapping = {**mapping, "kind": "hand", "urdf": f"{name}.urdf"}
    parsed = parse_spec(mapping, source_dir=folder)  # SpecError: 422
    if not isinstance(parsed, HandSpec):  # the kind is set to "hand" above
        raise ProblemError(422, "Invalid spec", "the spec is not a hand's")
    hand = Hand(text, parsed)  # frames the spec names must exist: 422 otherwise
    try:
        HandClearance(hand)
    except Exception as exc:
        raise ProblemError(422, "Invalid URDF", f"its collision geometry: {exc}") from exc
    folder.mkdir(parents=True, exist_ok=True)
    _write_atomically(folder / f"{name}.urdf", text)
    _write_atomically(folder / f"{name}.json", json.dumps(mapping))  # the spec last
    refresh()
    entry = hand_entries()[name]
    return _hand(name, entry)

"""The hands and arms the planner knows."""

from __future__ import annotations

from fastapi import APIRouter

from robot_models.errors import UnknownModelError
from robot_models.registry import ModelEntry, arm_entries, hand_entries, load_arm, load_hand
from robot_models.spec import ArmSpec, HandSpec
from schemas.service import ArmInfo, FingerInfo, HandInfo
from service.problems import PROBLEM_RESPONSES, ProblemError

router = APIRouter(prefix="/v1/models", tags=["models"], responses=PROBLEM_RESPONSES)


def _hand(name: str, entry: ModelEntry) -> HandInfo:
    spec = entry.spec
    assert isinstance(spec, HandSpec)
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
        assert isinstance(entry.spec, ArmSpec)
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

"""Arm and hand command packets (``GET /v1/plans/{id}/commands``); every finger quantity in
hand-frame (palm) coordinates, with K (x_cmd - contact) = force."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from schemas.common import Finite, PoseOut, Vector3, WireModel

Matrix3 = Annotated[list[Finite], Field(min_length=9, max_length=9)]  # row-major 3x3


class ArmCommandOut(WireModel):
    name: str
    hand_pose: PoseOut  # the hand (palm) frame in the arm's base frame
    approach_pose: PoseOut  # the palm backed off along its -x axis
    flange_pose: PoseOut
    joints: dict[str, Finite]
    approach_joints: dict[str, Finite]
    reachable: bool


class FingerCommandOut(WireModel):
    name: str
    contact: Vector3
    phalange_orientation: Matrix3
    stiffness: Matrix3
    force: Vector3 | None  # null: no grip forces hold the object (x_cmd is the contact)
    x_cmd: Vector3
    joints: dict[str, Finite]


class HandCommandOut(WireModel):
    name: str
    fingers: list[FingerCommandOut]


class Commands(WireModel):
    plan_id: str
    arm: ArmCommandOut | None
    hand: HandCommandOut | None

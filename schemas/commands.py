"""Arm and hand command packets (``GET /v1/plans/{id}/commands``); every finger quantity in
hand-frame (palm) coordinates, with K (x_cmd - contact) = force."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from schemas.common import Finite, PoseOut, Vector3, WireModel

Matrix3 = Annotated[list[Finite], Field(min_length=9, max_length=9)]  # row-major 3x3


class ArmCommandOut(WireModel):
    name: str
    """The arm (a bundled or uploaded arm's name)."""
    hand_pose: PoseOut
    """T_base_palm: the hand (palm) frame at the grasp, in the arm's base frame."""
    approach_pose: PoseOut
    """T_base_palm at the approach: the grasp pose backed off the approach distance against
    the approach direction (by default 5 cm along the palm's -x axis), base frame."""
    flange_pose: PoseOut
    """T_base_flange at the grasp: hand_pose through the inverse hand mount."""
    joints: dict[str, Finite]
    """[rad or m] the arm's joints at the grasp (its IK), by URDF joint name."""
    approach_joints: dict[str, Finite]
    """[rad or m] the arm's joints at the approach pose, by URDF joint name."""
    reachable: bool
    """Whether the IK reached both poses (false: do not run it)."""


class FingerCommandOut(WireModel):
    name: str
    """The finger (the hand spec's name)."""
    contact: Vector3
    """[m] the contact site on the object's surface, palm frame."""
    phalange_orientation: Matrix3
    """R_palm_tip: the last phalange's orientation in the palm frame, row-major 3x3."""
    stiffness: Matrix3
    """[N/m] K = k_n n n' + k_t (I - n n'), palm frame, row-major 3x3 (stiff along the
    contact normal n, compliant in the tangent plane)."""
    force: Vector3 | None
    """[N] the force the fingertip applies to the object (on the object, not on the
    finger: its normal part points into the object, along -n), palm frame; null: no grip
    forces hold the object (x_cmd is then the contact)."""
    x_cmd: Vector3
    """[m] the commanded fingertip position, palm frame: contact + K^-1 force, so
    K (x_cmd - contact) = force (inside the object when pressing)."""
    joints: dict[str, Finite]
    """[rad or m] the finger's joints at the grasp, by URDF joint name."""


class HandCommandOut(WireModel):
    name: str
    """The hand."""
    fingers: list[FingerCommandOut]
    """One packet per finger that holds a site."""


class Commands(WireModel):
    plan_id: str
    """The plan's id."""
    arm: ArmCommandOut | None
    """The arm's packet, in the request's frames; null: no arm (neither the request nor the
    query names one), or no hand pose."""
    hand: HandCommandOut | None
    """The hand's packets; null: the plan has no hand pose."""

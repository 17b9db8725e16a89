"""Command packets: the domain FingerCommand and ArmCommand to their wire form, and the
hand's packets as they are kept beside a stored plan (JSON text; ``null`` for none)."""

from __future__ import annotations

from collections.abc import Sequence

from pydantic import TypeAdapter

from schemas.commands import ArmCommandOut, FingerCommandOut, HandCommandOut
from service.mappers.geometry import floats, matrix_to_pose
from solvers.society.commands import ArmCommand, FingerCommand

_STORED = TypeAdapter(HandCommandOut | None)


def finger_command_out(fc: FingerCommand) -> FingerCommandOut:
    return FingerCommandOut(
        name=fc.name,
        contact=[float(x) for x in fc.contact],
        phalange_orientation=floats(fc.phalange_orientation),
        stiffness=floats(fc.stiffness),
        force=None if fc.force is None else [float(x) for x in fc.force],
        x_cmd=[float(x) for x in fc.x_cmd],
        joints=fc.joints,
    )


def hand_command_out(hand: str, fingers: Sequence[FingerCommand]) -> HandCommandOut:
    return HandCommandOut(name=hand, fingers=[finger_command_out(fc) for fc in fingers])


def arm_command_out(ac: ArmCommand) -> ArmCommandOut:
    return ArmCommandOut(
        name=ac.arm,
        hand_pose=matrix_to_pose(ac.T_base_palm),
        approach_pose=matrix_to_pose(ac.T_base_approach),
        flange_pose=matrix_to_pose(ac.T_base_flange),
        joints=ac.joints,
        approach_joints=ac.approach_joints,
        reachable=ac.reachable,
    )


def stored_hand_commands(hand: HandCommandOut | None) -> str:
    """The hand's packets as stored beside the plan."""
    return _STORED.dump_json(hand).decode()


def hand_commands_of(stored: str) -> HandCommandOut | None:
    return _STORED.validate_json(stored)

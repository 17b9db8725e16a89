"""A plan's hand packets rebuilt from its wire form (joints by name, contacts, forces): for
plans stored before packets were kept beside them, and for simulations of a plan given as
JSON. ``null_force`` says what a contact without grip forces commands: ``"zero"`` (the old
stored plans' convention) or ``"none"`` (stiffness only: no force is invented)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from robot_models.registry import load_hand
from schemas.commands import HandCommandOut
from schemas.plan import Plan
from service.mappers.commands import hand_command_out
from service.mappers.geometry import pose_out_to_matrix
from solvers.society.commands import K_NORMAL, finger_command


def hand_commands_from_wire(
    plan: Plan, null_force: Literal["zero", "none"], k_tangent: float | None = None
) -> HandCommandOut | None:
    """The hand packets of ``plan``; None when it has no hand or no hand pose.
    ``k_tangent`` [N/m]: one fixed tangential stiffness instead of the policy's (the normal
    then max(K_NORMAL, k_tangent)), for what-ifs."""
    if plan.hand is None or plan.hand_pose is None:
        return None
    hand = load_hand(plan.hand)
    T = pose_out_to_matrix(plan.hand_pose)
    joints = {fo.name: fo.joints for fo in plan.fingers}
    fingers = []
    for c in plan.contacts:
        if c.finger is None:
            continue
        f = hand.finger(c.finger)
        q = np.array([joints[c.finger][j] for j in f.joint_names])
        if None in c.force:
            force = np.zeros(3) if null_force == "zero" else None
        else:
            force = np.array(c.force, dtype=float)
        k = (
            {}
            if k_tangent is None
            else {"k_normal": max(K_NORMAL, k_tangent), "k_tangent": k_tangent}
        )
        fingers.append(finger_command(hand, c.finger, q, T, c.position, c.normal, force, **k))
    return hand_command_out(hand.name, fingers)

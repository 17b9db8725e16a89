"""The arm packet as a VAL II program, the language of the paper's PUMA 560.

Poses are TRANS(x, y, z, o, a, t): millimetres and the O, A, T Euler angles in degrees
(Z-Y-Z: R = Rot_z(o) Rot_y(a) Rot_z(t)), of the flange in the arm's base frame. The
program goes to the approach pose, then makes a slow straight-line (MOVES) guarded move to
the grasp pose.
"""

from __future__ import annotations

import math

from robot_models.arrays import Array
from solvers.society.commands import ArmCommand


def oat(R: Array) -> tuple[float, float, float]:
    """Z-Y-Z Euler angles (o, a, t) [deg] with R = Rz(o) Ry(a) Rz(t)."""
    a = math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])
    if abs(math.sin(a)) < 1e-9:  # a = 0 or 180: o and t combine; put it all in o
        o = math.atan2(R[1, 0], R[0, 0]) if R[2, 2] > 0 else math.atan2(-R[1, 0], -R[0, 0])
        t = 0.0
    else:
        o = math.atan2(R[1, 2], R[0, 2])
        t = math.atan2(R[2, 1], -R[2, 0])
    return math.degrees(o), math.degrees(a), math.degrees(t)


def trans(T: Array) -> str:
    o, a, t = oat(T[:3, :3])
    x, y, z = (1000 * T[:3, 3]).tolist()
    return f"TRANS({x:.2f}, {y:.2f}, {z:.2f}, {o:.3f}, {a:.3f}, {t:.3f})"


def program(plan_id: str, arm: ArmCommand, approach_flange: Array) -> str:
    """A VAL II program for the arm's command; ``approach_flange`` is T_base_flange at the
    approach pose."""
    lines = [
        f".PROGRAM grasp_{plan_id}()",
        f"    ; grasp-society plan {plan_id}: {arm.arm}, flange poses in the base frame",
        f"    ; reachable: {'yes' if arm.reachable else 'NO - do not run'}",
        f"    SET approach = {trans(approach_flange)}",
        f"    SET grasp = {trans(arm.T_base_flange)}",
        "    SPEED 20",
        "    MOVE approach",
        "    BREAK",
        "    SPEED 5",
        "    MOVES grasp",
        "    BREAK",
        ".END",
    ]
    return "\n".join(lines) + "\n"

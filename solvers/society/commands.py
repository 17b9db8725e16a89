"""Command packets for the arm and the hand (paper section 3).

The arm receives the hand frame as a homogeneous transform in its base frame, reached by
first going to an approach pose backed off along the approach direction (the palm's
-x axis, out of the virtual object) and then by a compliant guarded move; its joints come
from the arm IK with the hand's mount transform T_flange_palm. The hand receives, per
finger and in hand-frame (palm) coordinates: the contact site, the last phalange's
orientation, a Cartesian stiffness matrix K, the commanded force from the grasp force
optimization, the commanded position x_cmd = contact + K^-1 f (so K (x_cmd - contact) = f)
and the joint angles.

Stiffness policy: stiff along the contact normal (``k_normal``, default 400 N/m), compliant
in the tangent plane (``k_tangent``, default 100 N/m): K = k_n n n' + k_t (I - n n'). It
is symmetric positive definite, so x_cmd exists; the stiff normal holds the squeeze, the
soft tangent directions let the fingertip settle on the surface during the guarded move.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arm import Arm
from robot_models.arrays import Array
from robot_models.hand import Hand
from robot_models.transforms import inverse
from solvers.errors import SubproblemError
from solvers.subproblems.ik import IKResult, arm_ik

# Default mount: the palm's back face on the flange, palm x (toward the object) along the
# flange z (the tool axis), palm y along flange y; 30 mm from the flange to the palm origin.
DEFAULT_MOUNT = np.array(
    [[0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.03], [0.0, 0.0, 0.0, 1.0]]
)


@dataclass(frozen=True)
class Mounting:
    """The arm's base in the world T_world_base, the hand on the flange T_flange_palm, and
    the approach: a unit direction (palm frame, the palm's motion toward the object) and a
    distance [m]."""

    T_world_base: Array = field(default_factory=lambda: np.eye(4))
    T_flange_palm: Array = field(default_factory=lambda: DEFAULT_MOUNT.copy())
    approach_direction: Array = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    approach_distance: float = 0.05


def mounted_arm_command(arm: Arm, T_world_palm: ArrayLike, mounting: Mounting) -> ArmCommand:
    """``arm_command`` with the mounting's frames and approach."""
    return arm_command(
        arm,
        T_world_palm,
        mounting.T_world_base,
        mounting.T_flange_palm,
        mounting.approach_distance,
        mounting.approach_direction,
    )


@dataclass(frozen=True)
class ArmCommand:
    arm: str
    T_base_palm: Array  # the hand frame in the arm's base frame
    T_base_approach: Array  # the palm's approach pose, backed off against the approach
    T_base_flange: Array
    joints: dict[str, float]
    approach_joints: dict[str, float]
    reachable: bool
    ik: IKResult


@dataclass(frozen=True)
class FingerCommand:
    name: str
    contact: Array  # palm frame [m]
    phalange_orientation: Array  # R_palm_tip (3, 3)
    stiffness: Array  # K (3, 3) [N/m], palm frame
    force: Array | None  # palm frame [N]; None: no grip forces hold the object
    x_cmd: Array  # palm frame [m]; the contact itself when no force is commanded
    joints: dict[str, float]


def stiffness(normal: ArrayLike, k_normal: float = 400.0, k_tangent: float = 100.0) -> Array:
    """K = k_n n n' + k_t (I - n n') [N/m] for a unit normal n."""
    if not (k_normal > 0 and k_tangent > 0):
        raise SubproblemError("stiffnesses must be > 0")
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    N = np.outer(n, n)
    return np.asarray(k_normal * N + k_tangent * (np.eye(3) - N))


def finger_command(
    hand: Hand,
    finger: str,
    q: ArrayLike,
    T_world_palm: ArrayLike,
    contact_world: ArrayLike,
    normal_world: ArrayLike,
    force_world: ArrayLike | None,
    k_normal: float = 400.0,
    k_tangent: float = 100.0,
) -> FingerCommand:
    f = hand.finger(finger)
    q = np.asarray(q, float)
    T_palm_world = inverse(np.asarray(T_world_palm, float))
    R = T_palm_world[:3, :3]
    contact = R @ np.asarray(contact_world, float) + T_palm_world[:3, 3]
    normal = R @ np.asarray(normal_world, float)
    force = None if force_world is None else R @ np.asarray(force_world, float)
    K = stiffness(normal, k_normal, k_tangent)
    return FingerCommand(
        finger,
        contact,
        f.tip_pose(q)[:3, :3],
        K,
        force,
        contact if force is None else contact + np.linalg.solve(K, force),
        hand.finger_joints(finger, q),
    )


def arm_command(
    arm: Arm,
    T_world_palm: ArrayLike,
    T_world_base: ArrayLike | None = None,
    T_flange_palm: ArrayLike | None = None,
    approach_distance: float = 0.05,
    approach_direction: ArrayLike = (1.0, 0.0, 0.0),
) -> ArmCommand:
    """The arm's packet: hand frame, approach pose and joints (IK with the mount). The
    approach pose is the hand frame backed off ``approach_distance`` [m] against the unit
    ``approach_direction`` (palm frame: the palm's motion toward the object)."""
    T_wb = np.eye(4) if T_world_base is None else np.asarray(T_world_base, float)
    M = DEFAULT_MOUNT if T_flange_palm is None else np.asarray(T_flange_palm, float)
    T_base_palm = inverse(T_wb) @ np.asarray(T_world_palm, float)
    back = np.eye(4)
    # + 0.0: no negative zeros, so the default gives the numbers it always gave
    back[:3, 3] = -float(approach_distance) * np.asarray(approach_direction, float) + 0.0
    T_base_approach = T_base_palm @ back
    T_base_flange = T_base_palm @ inverse(M)
    ik = arm_ik(arm, T_base_flange)
    approach = arm_ik(arm, T_base_approach @ inverse(M), q0=ik.q)
    joints = dict(zip(arm.joint_names, (float(x) for x in ik.q), strict=True))
    approach_joints = dict(zip(arm.joint_names, (float(x) for x in approach.q), strict=True))
    return ArmCommand(
        arm.name,
        T_base_palm,
        T_base_approach,
        T_base_flange,
        joints,
        approach_joints,
        ik.converged and approach.converged,
        ik,
    )

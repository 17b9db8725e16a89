"""Command packets for the arm and the hand (paper section 3).

The arm receives the hand frame as a homogeneous transform in its base frame, reached by
first going to an approach pose backed off along the approach direction (the palm's
-x axis, out of the virtual object) and then by a compliant guarded move; its joints come
from the arm IK with the hand's mount transform T_flange_palm. The hand receives, per
finger and in hand-frame (palm) coordinates: the contact site, the last phalange's
orientation, a Cartesian stiffness matrix K, the commanded force from the grasp force
optimization, the commanded position x_cmd = contact + K^-1 f (so K (x_cmd - contact) = f)
and the joint angles.

Stiffness policy: stiff along the contact normal (``k_normal``, default 1000 N/m), more
compliant in the tangent plane: K = k_n n n' + k_t (I - n n'). It is symmetric positive definite, so
x_cmd exists; the stiff normal holds the squeeze, the compliant tangent directions let the
fingertip settle on the surface during the guarded move. The tangential stiffness is sized
per contact (``tangent_stiffness``): a fingertip of radius r pressing with f_n on a surface
whose largest principal curvature there is kappa = 1 / R rolls, and the contact loses
f_n / (R + r) = f_n kappa / (1 + kappa r) of its sideways stiffness (0 on a plane or a
concave patch). k_t is ``TANGENT_MARGIN`` (2) times that loss, so at least half of the
commanded tangential stiffness remains while pressing, and never below ``K_TANGENT_MIN``
(300 N/m). The grip forces are sized with this same stiffness (``grip``: how a push is
shared), and in physics the earlier 400 / 100 N/m let the held object drift several mm and
turn 5-15 deg on release (the suite's hold rate 10 / 48 against 18 / 48 with these,
``benchmarks/holds.py``). Where 2 f_n / (R + r) exceeds k_normal the normal is
raised to k_t (K isotropic): the normal is never softer than the tangent.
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


K_NORMAL = 400.0  # [N/m] along the contact normal
POINT_TIP_RADIUS = 0.01  # [m] the fingertip sphere that executes a point contact (no hand)
K_TANGENT_MIN = 300.0  # [N/m] the least tangential stiffness
TANGENT_MARGIN = 2.0  # k_t >= this multiple of the rolling loss f_n / (R + r)


def stiffness(normal: ArrayLike, k_normal: float = 400.0, k_tangent: float = 100.0) -> Array:
    """K = k_n n n' + k_t (I - n n') [N/m] for a unit normal n."""
    if not (k_normal > 0 and k_tangent > 0):
        raise SubproblemError("stiffnesses must be > 0")
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    N = np.outer(n, n)
    return np.asarray(k_normal * N + k_tangent * (np.eye(3) - N))


def contact_curvature(shape_operator: ArrayLike) -> float:
    """The largest principal curvature kappa = 1 / R [1/m] of a surface point from its shape
    operator S (dn = S dp, outward normal): 0 on a plane, > 0 convex, < 0 concave."""
    S = np.asarray(shape_operator, float)
    S = 0.5 * (S + S.T)
    k = float(np.max(np.linalg.eigvalsh(S)))
    return k if np.isfinite(k) else 0.0


def rolling_loss(normal_force: float, curvature: float, tip_radius: float) -> float:
    """f_n / (R + r) [N/m] = f_n kappa / (1 + kappa r): the sideways stiffness a fingertip of
    radius r pressing with f_n loses on a surface of curvature kappa = 1 / R (0 where the
    surface is flat or concave, kappa <= 0)."""
    k, r, fn = float(curvature), float(tip_radius), abs(float(normal_force))
    if not (k > 0 and np.isfinite(fn)):
        return 0.0
    return fn * k / (1.0 + k * max(r, 0.0))


def tangent_stiffness(
    normal_force: float,
    curvature: float,
    tip_radius: float,
    k_min: float = K_TANGENT_MIN,
    margin: float = TANGENT_MARGIN,
) -> float:
    """k_t = max(k_min, margin f_n / (R + r)) [N/m] (``rolling_loss``)."""
    return max(float(k_min), float(margin) * rolling_loss(normal_force, curvature, tip_radius))


def contact_stiffness(
    normal_force: float, curvature: float, tip_radius: float, k_normal: float = K_NORMAL
) -> tuple[float, float]:
    """(k_n, k_t) [N/m] of a packet pressing with ``normal_force`` [N]: k_t the policy's
    ``tangent_stiffness``, k_n = max(k_normal, k_t)."""
    k_t = tangent_stiffness(normal_force, curvature, tip_radius)
    return max(float(k_normal), k_t), k_t


def finger_command(
    hand: Hand,
    finger: str,
    q: ArrayLike,
    T_world_palm: ArrayLike,
    contact_world: ArrayLike,
    normal_world: ArrayLike,
    force_world: ArrayLike | None,
    k_normal: float = K_NORMAL,
    k_tangent: float | None = None,
    curvature: float = 0.0,
) -> FingerCommand:
    """One finger's packet. ``k_tangent`` None: the policy's ``tangent_stiffness`` from the
    commanded normal force, the surface's ``curvature`` [1/m] at the contact (largest
    principal; 0: a plane) and the fingertip radius, with the normal raised to it where it
    would exceed ``k_normal``; a number: that tangential stiffness, fixed."""
    f = hand.finger(finger)
    q = np.asarray(q, float)
    T_palm_world = inverse(np.asarray(T_world_palm, float))
    R = T_palm_world[:3, :3]
    contact = R @ np.asarray(contact_world, float) + T_palm_world[:3, 3]
    normal = R @ np.asarray(normal_world, float)
    force = None if force_world is None else R @ np.asarray(force_world, float)
    if k_tangent is None:
        fn = 0.0 if force is None else float(force @ normal) / float(np.linalg.norm(normal))
        k_normal, k_tangent = contact_stiffness(fn, curvature, f.tip_radius, k_normal)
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

"""The motion around a grasp, for robot software: the open hand before it (the pre-grasp
posture), the arm's straight-line approach as joint waypoints, and their timing.

Open hand: each finger that holds a site moves its fingertip ``OPEN_DISTANCE`` out along
its contact's outward normal (damped least squares, inside the joint limits, as far as they
let it); an idle finger stays where the plan put it.

Timing: a move between two joint configurations takes the least time in which every joint,
moving at constant velocity, stays within ``speed`` times its URDF velocity limit; so the
velocity limits hold by construction. The hand opens and closes at ``HAND_SPEED``; the arm's
approach is the VAL II program's guarded move, ``ARM_SPEED`` (its ``SPEED 5``).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from robot_models.arm import Arm
from robot_models.arrays import Array
from robot_models.hand import Finger, Hand, require_fixed_to_root
from solvers.errors import SubproblemError
from solvers.subproblems.ik import arm_ik

OPEN_DISTANCE = 0.02  # [m] how far each fingertip backs off its contact to open the hand
HAND_SPEED = 0.2  # fraction of a hand joint's velocity limit when opening or closing
ARM_SPEED = 0.05  # fraction of an arm joint's velocity limit on the approach
DEFAULT_VELOCITY = 1.0  # [rad/s or m/s] for a joint whose URDF gives no positive limit
MIN_MOVE_S = 0.01  # [s] the shortest move (a move of no joint still takes this)
APPROACH_STEPS = 4  # straight-line segments of the arm's approach
MAX_STEP = 0.5  # [rad] a larger joint change between waypoints: the IK changed branch


def open_finger(
    finger: Finger,
    q: ArrayLike,
    outward: ArrayLike,
    distance: float = OPEN_DISTANCE,
    iterations: int = 50,
    damping: float = 1e-3,
) -> Array:
    """The finger's joints with its fingertip moved ``distance`` [m] along the unit
    ``outward`` (palm frame) from where it is at ``q``, within the joint limits."""
    q = finger.clip(q)
    n = np.asarray(outward, float)
    n = n / np.linalg.norm(n)
    target = finger.fingertip(q) + distance * n
    x = q.copy()
    for _ in range(iterations):
        e = target - finger.fingertip(x)
        if float(np.linalg.norm(e)) < 1e-7:
            break
        J = finger.jacobian(x)
        dq = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(3), e)
        x = finger.clip(x + dq)
    return x


def link_in_palm(hand: Hand, link: str) -> Array:
    """T_palm_link (4, 4) of a hand frame rigidly attached to the palm (a SpecError
    otherwise: a frame moved by a joint has no one pose in the palm)."""
    fid = require_fixed_to_root(hand.model, link, "end-effector")
    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, hand.q_nominal)
    return np.asarray(data.oMf[hand.palm_frame_id].actInv(data.oMf[fid]).homogeneous)


def velocity_limits(model: pin.Model, joint_names: tuple[str, ...]) -> Array:
    """Each named 1-dof joint's URDF velocity limit [rad/s or m/s]; ``DEFAULT_VELOCITY``
    where the URDF gives none (zero, negative or not finite)."""
    out = []
    for name in joint_names:
        v = float(model.velocityLimit[model.joints[model.getJointId(name)].idx_v])
        out.append(v if np.isfinite(v) and v > 0 else DEFAULT_VELOCITY)
    return np.array(out)


def move_time(q0: ArrayLike, q1: ArrayLike, v_max: ArrayLike, speed: float) -> float:
    """[s] The least time to go from q0 to q1 at constant joint velocities within
    ``speed`` * ``v_max`` (at least ``MIN_MOVE_S``)."""
    if not 0 < speed <= 1:
        raise SubproblemError("speed is a fraction of the velocity limits, in (0, 1]")
    dq = np.abs(np.asarray(q1, float) - np.asarray(q0, float))
    return max(MIN_MOVE_S, float(np.max(dq / (speed * np.asarray(v_max, float)), initial=0.0)))


def times_from_start(Q: ArrayLike, v_max: ArrayLike, speed: float) -> Array:
    """[s] time_from_start of each waypoint (rows of Q): 0, then each move's least time."""
    Q = np.atleast_2d(np.asarray(Q, float))
    steps = [move_time(a, b, v_max, speed) for a, b in itertools.pairwise(Q)]
    return np.concatenate([[0.0], np.cumsum(steps)])


@dataclass(frozen=True)
class HandPostures:
    """The hand's open (pre-grasp) and grasp postures over ``joint_names``, and the time
    [s] to go from one to the other at ``HAND_SPEED``."""

    joint_names: tuple[str, ...]
    open: Array
    grasp: Array
    duration: float


def hand_postures(
    hand: Hand,
    joints: Mapping[str, Mapping[str, float]],
    outward: Mapping[str, ArrayLike],
    distance: float = OPEN_DISTANCE,
) -> HandPostures:
    """Every finger's joints (``joints``: finger -> joint -> position, as planned) and the
    open hand: each finger in ``outward`` (finger -> outward contact normal, palm frame)
    opened by ``distance`` [m]; the others as planned."""
    names: list[str] = []
    grasp: list[float] = []
    opened: list[float] = []
    for fname in hand.finger_names:
        f = hand.finger(fname)
        q = np.array([joints[fname][j] for j in f.joint_names], dtype=float)
        qo = open_finger(f, q, outward[fname], distance) if fname in outward else q
        names += f.joint_names
        grasp += q.tolist()
        opened += qo.tolist()
    v_max = velocity_limits(hand.model, tuple(names))
    duration = move_time(opened, grasp, v_max, HAND_SPEED)
    return HandPostures(tuple(names), np.array(opened), np.array(grasp), duration)


def straight_line(T0: ArrayLike, T1: ArrayLike, steps: int) -> list[Array]:
    """``steps`` + 1 poses from T0 to T1 along exp(s log(T0^-1 T1)), s in [0, 1]: a straight
    line when the orientation does not change."""
    a = pin.SE3(np.asarray(T0, float))
    d = pin.log6(a.actInv(pin.SE3(np.asarray(T1, float))))
    return [(a * pin.exp6(s * d)).homogeneous for s in np.linspace(0.0, 1.0, steps + 1)]


@dataclass(frozen=True)
class ArmPath:
    """The arm's joint waypoints (rows) over ``joint_names``, their times [s] and whether
    every waypoint's IK converged on one branch."""

    joint_names: tuple[str, ...]
    positions: Array
    times: Array
    feasible: bool


def approach_path(
    arm: Arm,
    T_base_flange_approach: ArrayLike,
    q_approach: ArrayLike,
    q_grasp: ArrayLike,
    T_base_flange_grasp: ArrayLike,
    steps: int = APPROACH_STEPS,
) -> ArmPath:
    """The flange's straight line from approach to grasp as joint waypoints (each IK
    started from the one before), from ``q_approach`` to ``q_grasp``, timed at
    ``ARM_SPEED``."""
    poses = straight_line(T_base_flange_approach, T_base_flange_grasp, steps)
    Q = [np.asarray(q_approach, float)]
    feasible = True
    for T in poses[1:-1]:
        ik = arm_ik(arm, T, q0=Q[-1])
        feasible = feasible and ik.converged
        Q.append(ik.q)
    Q.append(np.asarray(q_grasp, float))
    P = np.array(Q)
    feasible = feasible and bool(np.all(np.abs(np.diff(P, axis=0)) <= MAX_STEP))
    v_max = velocity_limits(arm.model, arm.joint_names)
    return ArmPath(arm.joint_names, P, times_from_start(P, v_max, ARM_SPEED), feasible)

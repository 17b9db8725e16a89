"""Inverse kinematics of a finger (fingertip onto a point) and of an arm (flange onto a
pose), by iterating the differential IK QP (``differential_ik``).

e is the task error: fingertip centre to its target point, or the flange's position and
rotation-vector error to its target pose. For a finger, dq_pref spends the redundant
degrees of freedom on conditioning: the gradient of the weighted manipulability index
projected onto the Jacobian's null space, so it never fights the target. A target out of
reach ends with ``converged = False`` and the reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from robot_models.arm import Arm
from robot_models.arrays import Array
from robot_models.hand import Finger
from solvers.errors import SubproblemError
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.differential_ik import DifferentialIK

__all__ = ["DifferentialIK", "IKResult", "arm_ik", "finger_ik", "rotation_vector"]


@dataclass(frozen=True)
class IKResult:
    q: Array
    converged: bool
    status: str  # "converged" | "unreachable" | "error"
    position_error: float  # [m]
    rotation_error: float  # [rad] (0 for a finger)
    iterations: int
    info: SolveInfo  # the last QP's


def finger_ik(
    finger: Finger,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    tol: float = 1e-7,
    max_iterations: int = 100,
    max_step: float = 0.2,
    condition: bool = True,
    options: SolverOptions | None = None,
    solver: DifferentialIK | None = None,
) -> IKResult:
    """Joint positions putting the fingertip-sphere centre on ``target`` (palm frame) [m]."""
    x = np.asarray(target, float)
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise SubproblemError("a fingertip target must be 3 finite numbers")
    ik = solver or DifferentialIK(finger.dof, 3, options)

    def evaluate(q: Array) -> tuple[Array, Array]:
        tip, J = finger.tip_and_jacobian(q)  # one kinematics pass
        return x - tip, J

    def preference(q: Array, J: Array) -> Array:
        # Null-space ascent of the weighted index, 0.02 rad per iteration at most.
        eps = 1e-6
        E = np.eye(finger.dof) * eps
        _, fp = finger.batch_index(np.clip(q + E, finger.lower, finger.upper))
        _, fm = finger.batch_index(np.clip(q - E, finger.lower, finger.upper))
        g = (fp - fm) / (2 * eps)
        N = np.eye(finger.dof) - np.linalg.pinv(J) @ J
        d = N @ g
        nd = float(np.linalg.norm(d))
        return np.zeros(finger.dof) if nd < 1e-12 else 0.02 * d / nd

    q, e, it, info = ik.run(
        finger.nominal if q0 is None else q0,
        finger.lower,
        finger.upper,
        evaluate,
        tol,
        max_iterations,
        max_step,
        1e-8,
        preference if condition else None,
        pref_weight=1e-3,
    )
    err = float(np.linalg.norm(e))
    return _result(q, err, 0.0, err <= tol * 10, it, info)


def arm_ik(
    arm: Arm,
    T_target: ArrayLike,
    q0: ArrayLike | None = None,
    tol: float = 1e-7,
    max_iterations: int = 200,
    max_step: float = 0.3,
    options: SolverOptions | None = None,
) -> IKResult:
    """Joint positions putting the flange at T_base_flange = ``T_target``."""
    T = np.asarray(T_target, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise SubproblemError("an arm target must be a finite 4x4 transform")
    ik = DifferentialIK(arm.dof, 6, options)

    def evaluate(q: Array) -> tuple[Array, Array]:
        C = arm.flange_pose(q)
        return np.concatenate(
            [T[:3, 3] - C[:3, 3], rotation_vector(T[:3, :3] @ C[:3, :3].T)]
        ), arm.jacobian(q)

    starts = [arm.nominal if q0 is None else np.asarray(q0, float)]
    rng = np.random.default_rng(0)
    for _ in range(4):  # a few restarts: Newton from one seed can stall at a joint limit
        starts.append(arm.lower + rng.uniform(0.2, 0.8, arm.dof) * (arm.upper - arm.lower))
    tried: list[IKResult] = []
    for start in starts:
        q, e, it, info = ik.run(
            start, arm.lower, arm.upper, evaluate, tol, max_iterations, max_step, 1e-6
        )
        ep, er = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        res = _result(q, ep, er, ep <= tol * 10 and er <= tol * 10, it, info)
        if res.converged:
            return res
        tried.append(res)
    # The first of the least total error (min keeps the first of equals, as NaN compares).
    return min(tried, key=lambda r: r.position_error + r.rotation_error)


def _result(q: Array, ep: float, er: float, ok: bool, it: int, info: SolveInfo) -> IKResult:
    if ok:
        status = "converged"
    elif not info.status.usable:
        status = "error"
    else:
        status = "unreachable"
    return IKResult(q, ok, status, ep, er, it, info)


def rotation_vector(R: ArrayLike) -> Array:
    """The axis-angle vector of a rotation matrix (log map, Pinocchio's log3), angle in
    [0, pi]; accurate near 0 and pi alike."""
    return np.asarray(pin.log3(np.ascontiguousarray(np.asarray(R, float))))

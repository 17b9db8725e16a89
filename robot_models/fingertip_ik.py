"""Fingertip inverse kinematics: damped least-squares steps onto palm-frame target points.

The one fingertip IK of the models (the workspace builder's polish and the workspace
model's lookup both use it). Each step moves every configuration of a batch by

    dq = J^T (J J^T + lambda I)^-1 (x - p(q))

(the minimizer of ||J dq - e||^2 + lambda ||dq||^2, solved as a 3 x 3 system), then clips
it into the joint limits. The planner's own finger IK (``solvers/subproblems/ik.py``) is a
QP over the same objective with the limits and a step bound as constraints.
"""

from __future__ import annotations

import numpy as np

from robot_models.arrays import Array
from robot_models.hand import Finger


def reach_points(
    finger: Finger,
    Q: Array,
    X: Array,
    iterations: int,
    damping: float = 1e-10,
    tol: float = 0.0,
) -> Array:
    """Configurations (N, n) moved from ``Q`` (N, n) [rad] toward putting each fingertip
    centre on its palm-frame target ``X`` (N, 3) [m], by at most ``iterations`` steps of
    damping ``damping`` [m^2], each clipped into the joint limits. With ``tol`` > 0 [m] the
    steps stop as soon as every tip is within ``tol`` of its target."""
    eye = damping * np.eye(3)
    for _ in range(iterations):
        p, J = finger.batch(Q)
        if tol > 0 and np.all(np.linalg.norm(X - p, axis=1) <= tol):
            break
        y = np.linalg.solve(J @ np.transpose(J, (0, 2, 1)) + eye, (X - p)[..., None])[..., 0]
        Q = np.clip(Q + np.einsum("nji,nj->ni", J, y), finger.lower, finger.upper)
    return Q

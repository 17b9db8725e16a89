"""The paper's rank criterion (2.2.4): the rank of the union of the contact wrench spaces.

The union is spanned by the columns of [G_1 S_1, ..., G_n S_n] (unit normal and
friction-scaled tangential wrenches, S_i = diag(1, mu_i, mu_i)). Its rank counts the
singular values above ``RANK_TOLERANCE`` times the largest: 1e-9, far above the rounding
error of geometry computed in double precision (about 1e-15 relative) and far below any
physically meaningful wrench (a torque lever of 1e-9 torque scales, i.e. 50 nm on the
paper's cylinder).
"""

from __future__ import annotations

import numpy as np

from robot_models.arrays import Array
from solvers.subproblems.contact_system import ContactSystem

RANK_TOLERANCE = 1e-9


def wrench_singular_values(system: ContactSystem) -> Array:
    """Singular values (6,) of the union's spanning matrix (zeros past its column count)."""
    W = system.unit_wrenches
    s = np.zeros(6)
    if W.size:
        sv = np.linalg.svd(W, compute_uv=False)
        s[: len(sv)] = sv
    return s


def wrench_rank(system: ContactSystem, tol: float = RANK_TOLERANCE) -> int:
    s = wrench_singular_values(system)
    return int(np.sum(s > tol * max(float(s[0]), np.finfo(float).tiny)))


def wrench_space_basis(system: ContactSystem, tol: float = RANK_TOLERANCE) -> Array:
    """Orthonormal basis (6, r) of the union of the contact wrench spaces."""
    W = system.unit_wrenches
    if not W.size:
        return np.zeros((6, 0))
    U, s, _ = np.linalg.svd(W, full_matrices=False)
    r = int(np.sum(s > tol * max(float(s[0]), np.finfo(float).tiny)))
    return np.asarray(U[:, :r])

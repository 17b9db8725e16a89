"""The small dense solves of the IK step (``differential_ik``): the box-constrained QP by
active sets, and a positive definite linear system without ``np.linalg.solve``'s dispatch.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from robot_models.arrays import Array

# numpy's own gufunc behind np.linalg.solve (numpy 2); None in a numpy without it
_solve1: Callable[..., Array] | None = getattr(
    getattr(np.linalg, "_umath_linalg", None), "solve1", None
)


def solve_positive_definite(H: Array, c: Array) -> Array:
    """np.linalg.solve(H, c) for one positive definite H: numpy's own gufunc (the same
    LAPACK call, the same bits) without the checks and error-state set-up of its dispatch,
    three quarters of its cost at IK sizes; np.linalg.solve (its errors) where the result
    is not finite or numpy lacks the gufunc."""
    if _solve1 is not None:
        x = _solve1(H, c, signature="dd->d")
        if math.isfinite(float(x.dot(x))):
            return np.asarray(x)
    return np.asarray(np.linalg.solve(H, c))


def box_qp(
    H: Array, c: Array, lo: Array, hi: Array, tol: float = 1e-12, x0: Array | None = None
) -> tuple[Array, Array] | None:
    """The exact minimizer of 1/2 x'Hx - c'x over lo <= x <= hi (H positive definite) by
    primal active sets, with its bound multipliers (x, y) (y > 0 at an upper bound, < 0 at a
    lower one, OSQP's convention); None when the KKT conditions are not met within a few
    passes (the caller then solves the QP). ``x0``: the unconstrained minimizer H^-1 c when
    the caller has it (the first pass's own solve, with no bound active)."""
    n = len(c)
    at_lo, at_hi = np.zeros(n, bool), np.zeros(n, bool)
    for k in range(2 * n + 2):
        free = ~(at_lo | at_hi)
        if k == 0 and x0 is not None:
            x = np.array(x0, dtype=float)
        else:
            x = np.where(at_lo, lo, np.where(at_hi, hi, 0.0))
            f = np.flatnonzero(free)
            if len(f):
                b = np.flatnonzero(~free)
                rhs = c[f] - H[f[:, None], b] @ x[b]
                x[f] = solve_positive_definite(H[f[:, None], f], rhs)
        below, above = free & (x < lo - tol), free & (x > hi + tol)
        if below.any() or above.any():
            at_lo |= below
            at_hi |= above
            continue
        y = c - H @ x  # -grad: must be <= 0 at a lower bound, >= 0 at an upper one
        bad = (at_lo & (y > tol)) | (at_hi & (y < -tol))
        if not bad.any():
            return np.clip(x, lo, hi), np.where(free, 0.0, y)
        worst = int(np.argmax(np.where(bad, np.abs(y), -1.0)))
        at_lo[worst] = at_hi[worst] = False
    return None

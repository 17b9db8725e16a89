"""What a finger can follow, linearized: the fingertip displacement a step asks for must
come from joint motions inside the joint limits, J dq = M step, q_min <= q + dq <= q_max.

``FingerReach`` is the data; ``ReachRows`` writes it into a direct QuadraticProgram and
``cvxpy_reach`` into a cvxpy problem (its ``ReachParameters`` assigned from the data).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.qp import QuadraticProgram

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp


@dataclass(frozen=True)
class FingerReach:
    """J (3, n) fingertip Jacobian (palm frame), q (n,) and its limits (n,), and M (3, k):
    the palm-frame fingertip displacement per unit of the k step variables it follows.
    ``field_gradient`` (3,), ``field`` and ``field_floor`` optionally keep the tip in the
    workspace model's reachable region: field + grad . dp >= floor."""

    J: Array
    q: Array
    lower: Array
    upper: Array
    M: Array
    field_gradient: Array | None = None
    field: float = 0.0
    field_floor: float = 0.0

    def __post_init__(self) -> None:
        n = self.q.shape[0]
        if self.J.shape != (3, n) or self.lower.shape != (n,) or self.upper.shape != (n,):
            raise SubproblemError("FingerReach: J must be (3, n), q and limits (n,)")
        if self.M.shape[0] != 3:
            raise SubproblemError("FingerReach: M must have 3 rows")
        for a in (self.J, self.q, self.lower, self.upper, self.M):
            if not np.isfinite(a).all():
                raise SubproblemError("FingerReach data must be finite")

    @property
    def dof(self) -> int:
        return int(self.q.shape[0])


class ReachRows:
    """Rows of one finger in a QuadraticProgram: its step columns and its dq columns."""

    def __init__(self, qp: QuadraticProgram, step_col: int, k: int, dq_col: int, n: int):
        self.qp, self.n = qp, n
        r = qp.rows(3, equality=True)  # J dq - M step = 0
        self._eq_row = r
        self._M = qp.a_block(r, step_col, (3, k))
        self._J = qp.a_block(r, dq_col, (3, n))
        r = qp.rows(n)  # q_min - q <= dq <= q_max - q
        self._box_row = r
        self._I = qp.a_block(r, dq_col, (n, n))
        r = qp.rows(1)  # grad . M step >= floor - field
        self._field_row = r
        self._G = qp.a_block(r, step_col, (1, k))
        self._constants_set = False
        self._field_off = False

    def set(self, reach: FingerReach) -> None:
        qp = self.qp
        qp.set_a(self._M, -reach.M)
        qp.set_a(self._J, reach.J)
        if not self._constants_set:  # the template keeps them between solves
            qp.u[self._eq_row : self._eq_row + 3] = 0.0
            qp.set_a(self._I, np.eye(self.n))
            self._constants_set = True
        qp.l[self._box_row : self._box_row + self.n] = reach.lower - reach.q
        qp.u[self._box_row : self._box_row + self.n] = reach.upper - reach.q
        if reach.field_gradient is None and self._field_off:
            return  # the inactive row (0 in [-1, 1]) is already in place
        gM, lo = field_row(reach)
        qp.set_a(self._G, gM[None, :])
        # One-sided in effect: the upper bound exceeds anything a step of 1 m could reach
        # (a finite, well-scaled bound: interior-point solvers dislike huge ones).
        qp.l[self._field_row] = lo
        qp.u[self._field_row] = abs(lo) + float(np.abs(gM).sum()) + 1.0
        self._field_off = reach.field_gradient is None


@dataclass(frozen=True)
class ReachParameters:
    """The cvxpy Parameters of one finger's reach rows (``cvxpy_reach``)."""

    M: cp.Parameter  # (3, k)
    J: cp.Parameter  # (3, n)
    lo: cp.Parameter  # (n,) q_min - q
    hi: cp.Parameter  # (n,) q_max - q
    g: cp.Parameter  # (k,) grad . M
    floor: cp.Parameter  # floor - field

    def assign(self, reach: FingerReach) -> None:
        self.M.value = reach.M
        self.J.value = reach.J
        self.lo.value = reach.lower - reach.q
        self.hi.value = reach.upper - reach.q
        self.g.value, self.floor.value = field_row(reach)


def cvxpy_reach(
    step: cp.Expression, dq: cp.Variable, n: int, k: int, name: str
) -> tuple[list[cp.Constraint], ReachParameters]:
    """The same constraints over Parameters; returns them and the parameters to assign."""
    P = ReachParameters(
        M=cp.Parameter((3, k), name=f"{name}_M"),
        J=cp.Parameter((3, n), name=f"{name}_J"),
        lo=cp.Parameter(n, name=f"{name}_lo"),
        hi=cp.Parameter(n, name=f"{name}_hi"),
        g=cp.Parameter(k, name=f"{name}_g"),
        floor=cp.Parameter(name=f"{name}_floor"),
    )
    cons = [P.J @ dq == P.M @ step, dq >= P.lo, dq <= P.hi, P.g @ step >= P.floor]
    return cons, P


def field_row(reach: FingerReach) -> tuple[Array, float]:
    """(grad . M, floor - field): the linearized workspace row; (0, -1) when there is none."""
    if reach.field_gradient is None:
        return np.zeros(reach.M.shape[1]), -1.0
    return np.asarray(reach.field_gradient @ reach.M), float(reach.field_floor - reach.field)

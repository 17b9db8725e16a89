"""Hand-frame step (subproblem 4, QP; paper 2.2.5).

The hand frame moves by a small twist xi = (v, w) [m, rad], expressed in the palm frame,
while the contact sites stay where they are on the object; a fingertip at palm-frame point
p_i then moves, in the palm frame, by dp_i = -(v + w x p_i) = M_i xi with
M_i = [-I, [p_i]x]. The QP

    minimize  1/2 xi' H xi + g' xi + eps sum ||dq_i||^2
    s.t.      |v_j| <= trust_v, |w_j| <= trust_w,  J_i dq_i = M_i xi,  limits on q_i + dq_i

takes H, g from one of two models:

* ``conditioning_model``: before the Object Prerogative converges, raise sum_i log f_i(p_i)
  of the fingers' workspace fields (log: the worst-conditioned finger counts most, moving
  the hand toward all fingers being well conditioned);
* ``task_model``: after, lower ||E(xi)||^2 ~ ||E0 + J_E xi||^2 given a Jacobian of the
  task-error residuals with respect to the twist.

``virtual_displacement_search`` is the paper's own method: try +- each of the six twist
axes, keep the displacement that lowers the error most, none if none does.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.transforms import skew
from solvers.errors import SubproblemError
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.qp import QuadraticProgram
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.subproblems.reach import FingerReach, ReachParameters, ReachRows, cvxpy_reach
from solvers.subproblems.subproblem import Subproblem

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp


def fingertip_motion(p_palm: ArrayLike) -> Array:
    """M (3, 6): palm-frame fingertip displacement per unit hand twist, contacts fixed."""
    return np.hstack([-np.eye(3), skew(np.asarray(p_palm, float))])


def conditioning_model(
    points: Array, fields: Array, gradients: Array, trust: float
) -> tuple[Array, Array]:
    """H, g raising sum_i log f_i: g = -sum_i M_i^T grad f_i / f_i and H = (|g| / trust) I,
    so the unconstrained step has length ``trust`` along the steepest ascent."""
    g = np.zeros(6)
    for p, f, gr in zip(points, fields, gradients, strict=True):
        g -= fingertip_motion(p).T @ (np.asarray(gr) / max(float(f), 1e-300))
    scale = float(np.linalg.norm(g)) / trust if np.any(g) else 1.0
    return scale * np.eye(6), g


def task_model(E0: Array, J_E: Array, damping: float = 1e-6) -> tuple[Array, Array]:
    """H, g of ||E0 + J_E xi||^2 + damping ||xi||^2 (E0 flattened residuals, J_E (., 6))."""
    return 2 * (J_E.T @ J_E + damping * np.eye(6)), 2 * J_E.T @ E0


@dataclass(frozen=True)
class HandStepData:
    """The checked inputs of one hand step."""

    H: Array  # (6, 6) symmetrized
    g: Array  # (6,)
    reach: tuple[FingerReach, ...]  # per finger holding a contact
    trust: Array  # (6,) [m, rad]: (trust_v,) * 3 + (trust_w,) * 3


@dataclass(frozen=True)
class HandStepResult:
    twist: Array  # (6,) (v [m], w [rad]) in the palm frame
    joint_steps: tuple[Array, ...]
    predicted_change: float  # 1/2 xi'H xi + g'xi
    info: SolveInfo
    data: HandStepData


@dataclass(frozen=True)
class HandStepProgram:
    """The direct QP over x = (xi, dq_1, ...): the block of H and each finger's reach rows."""

    program: QuadraticProgram
    P_twist: int
    reach: tuple[ReachRows, ...]


@dataclass(frozen=True)
class HandStepForm:
    """The cvxpy form, H entering as H_half with H = H_half' H_half (DPP)."""

    problem: cp.Problem
    xi: cp.Variable  # (6,)
    H_half: cp.Parameter  # (6, 6)
    g: cp.Parameter  # (6,)
    trust: cp.Parameter  # (6,)
    dq: list[cp.Variable]
    reach: list[ReachParameters]


class HandStep(Subproblem[HandStepData, HandStepResult, HandStepProgram, HandStepForm]):
    """Built once per (finger dofs); fingers that hold no contact are left out.
    ``solve(H, g, reach, trust_v, trust_w)`` re-solves."""

    conic = False

    def __init__(
        self, dofs: Sequence[int], options: SolverOptions | None = None, joint_damping: float = 1e-8
    ) -> None:
        self.dofs = tuple(int(d) for d in dofs)
        if any(d <= 0 for d in self.dofs):
            raise SubproblemError("every finger in a hand step needs at least one joint")
        self.eps = float(joint_damping)
        super().__init__(options or SolverOptions(solver="osqp"))

    def validate(
        self,
        H: ArrayLike,
        g: ArrayLike,
        reach: Sequence[FingerReach],
        trust_v: float,
        trust_w: float,
    ) -> HandStepData:
        Hm = np.asarray(H, float)
        gv = np.asarray(g, float)
        if (
            Hm.shape != (6, 6)
            or gv.shape != (6,)
            or not (np.all(np.isfinite(Hm)) and np.all(np.isfinite(gv)))
        ):
            raise SubproblemError("H must be a finite (6, 6) matrix and g a finite 6-vector")
        if len(reach) != len(self.dofs) or any(
            r.dof != n for r, n in zip(reach, self.dofs, strict=True)
        ):
            raise SubproblemError("reach data do not match the problem's finger dofs")
        if any(r.M.shape != (3, 6) for r in reach):
            raise SubproblemError("a hand step's reach maps need M of shape (3, 6)")
        if not (trust_v > 0 and trust_w > 0):
            raise SubproblemError("trust regions must be > 0")
        Hm = 0.5 * (Hm + Hm.T)
        trust = np.array([trust_v] * 3 + [trust_w] * 3)
        return HandStepData(Hm, gv, tuple(reach), trust)

    # --- direct path --------------------------------------------------------------------
    def build_direct(self) -> HandStepProgram:
        nq = sum(self.dofs)
        qp = QuadraticProgram(6 + nq)
        P_twist = qp.p_block(0, 0, (6, 6))
        P_joints = qp.p_block(6, 6, (nq, nq)) if nq else None
        r = qp.rows(6)
        box = qp.a_block(r, 0, (6, 6))
        reach = []
        col = 6
        for n in self.dofs:
            reach.append(ReachRows(qp, 0, 6, col, n))
            col += n
        qp.finalize()
        qp.set_a(box, np.eye(6))  # constant blocks, written once
        if P_joints is not None:
            qp.set_p(P_joints, 2 * self.eps * np.eye(nq))
        return HandStepProgram(qp, P_twist, tuple(reach))

    def solve_direct(self, data: HandStepData) -> HandStepResult:
        prog = self.program
        qp = prog.program
        qp.set_p(prog.P_twist, data.H)
        qp.q[:] = 0.0
        qp.q[:6] = data.g
        qp.l[:6], qp.u[:6] = -data.trust, data.trust
        for rows, r in zip(prog.reach, data.reach, strict=True):
            rows.set(r)
        sol = qp.solve(self.options)
        return self._result(sol.x, data, sol.info)

    def _result(self, x: Array, data: HandStepData, info: SolveInfo) -> HandStepResult:
        xi = x[:6]
        dq, off = [], 6
        for n in self.dofs:
            dq.append(x[off : off + n])
            off += n
        H, g = data.H, data.g
        change = float(0.5 * xi @ H @ xi + g @ xi) if info.status.usable else np.nan
        return HandStepResult(xi, tuple(dq), change, info, data)

    # --- cvxpy path ---------------------------------------------------------------------
    def formulate(self) -> HandStepForm:
        xi = cp.Variable(6, name="xi")
        Hh = cp.Parameter((6, 6), name="H_half")  # H = Hh' Hh (DPP-friendly quadratic)
        g = cp.Parameter(6, name="g")
        tr = cp.Parameter(6, nonneg=True, name="trust")
        cons = [cp.abs(xi) <= tr]
        dqs, params = [], []
        for i, n in enumerate(self.dofs):
            dq = cp.Variable(n, name=f"dq{i}")
            c, P = cvxpy_reach(xi, dq, n, 6, f"r{i}")
            cons += c
            dqs.append(dq)
            params.append(P)
        obj = 0.5 * cp.sum_squares(Hh @ xi) + g @ xi
        obj += sum(self.eps * cp.sum_squares(d) for d in dqs)
        return HandStepForm(cp.Problem(cp.Minimize(obj), cons), xi, Hh, g, tr, dqs, params)

    def build_cvxpy(self) -> cp.Problem:
        return self.cvxpy_form.problem

    def assign(self, form: HandStepForm, data: HandStepData) -> cp.Problem:
        w, V = np.linalg.eigh(data.H)
        form.H_half.value = np.diag(np.sqrt(np.maximum(w, 0.0))) @ V.T
        form.g.value = data.g
        form.trust.value = data.trust
        for P, r in zip(form.reach, data.reach, strict=True):
            P.assign(r)
        return form.problem

    def solve_cvxpy(self, data: HandStepData) -> HandStepResult:
        form = self.cvxpy_form
        info = solve_cvxpy(self.assign(form, data), self.options)
        if not info.status.usable or form.xi.value is None:
            x = np.full(6 + sum(self.dofs), np.nan)
        else:
            x = np.concatenate([form.xi.value, *[d.value for d in form.dq]])
        return self._result(x, data, info)


def virtual_displacements(step_v: float, step_w: float) -> Array:
    """(12, 6): +- each twist axis, translations by ``step_v`` [m], rotations ``step_w``."""
    steps = np.array([step_v] * 3 + [step_w] * 3)
    return np.concatenate([np.diag(steps), -np.diag(steps)])


def virtual_displacement_search(
    evaluate: Callable[[Array], float], current: float, step_v: float, step_w: float
) -> tuple[Array | None, float]:
    """The paper's search: the virtual displacement that reduces the error most, or None
    (with the current error) when none improves it."""
    best, best_value = None, current
    for xi in virtual_displacements(step_v, step_w):
        value = evaluate(xi)
        if np.isfinite(value) and value < best_value:
            best, best_value = xi, value
    return best, best_value

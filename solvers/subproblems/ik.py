"""Differential inverse kinematics with joint limits (subproblem 6, QP iterated).

Each iteration solves

    minimize  ||J dq - e||^2 + lambda ||dq||^2 + w ||dq - dq_pref||^2
    s.t.      max(q_min - q, -step) <= dq <= min(q_max - q, step)

with e the task error (fingertip centre to its target point; or the flange's position and
rotation-vector error to its target pose), until ||e|| is below the tolerance. For a
finger, dq_pref spends the redundant degrees of freedom on conditioning: the gradient of
the weighted manipulability index projected onto the Jacobian's null space, so it never
fights the target. A target out of reach ends with ``converged = False`` and the reason.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import ArrayLike

from robot_models.arm import Arm
from robot_models.arrays import Array
from robot_models.hand import Finger
from solvers.errors import SubproblemError
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.qp import QPSolution, QuadraticProgram
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus


@dataclass(frozen=True)
class IKResult:
    q: Array
    converged: bool
    status: str  # "converged" | "unreachable" | "error"
    position_error: float  # [m]
    rotation_error: float  # [rad] (0 for a finger)
    iterations: int
    info: SolveInfo  # the last QP's


class DifferentialIK:
    """The per-iteration QP, built once per (dof, task dimension)."""

    def __init__(self, dof: int, task_dim: int, options: SolverOptions | None = None) -> None:
        self.dof, self.task_dim = dof, task_dim
        self.options = options or SolverOptions(solver="osqp")
        qp = QuadraticProgram(dof)
        self._P = qp.p_block(0, 0, (dof, dof))
        r = qp.rows(dof)
        self._box = qp.a_block(r, 0, (dof, dof))
        qp.finalize()
        qp.set_a(self._box, np.eye(dof))
        self._qp = qp
        self._cvx: tuple | None = None

    def build_cvxpy(self) -> cp.Problem:
        """The same QP over cvxpy Parameters (DPP)."""
        if self._cvx is None:
            dq = cp.Variable(self.dof, name="dq")
            J = cp.Parameter((self.task_dim, self.dof), name="J")
            e = cp.Parameter(self.task_dim, name="e")
            wpref = cp.Parameter(self.dof, name="w_pref")  # w * dq_pref, one parameter (DPP)
            w = cp.Parameter(nonneg=True, name="w")
            lam = cp.Parameter(nonneg=True, name="lam")
            lo, hi = cp.Parameter(self.dof, name="lo"), cp.Parameter(self.dof, name="hi")
            obj = (
                cp.sum_squares(J @ dq - e)
                + lam * cp.sum_squares(dq)
                + w * cp.sum_squares(dq)
                - 2 * (wpref @ dq)
            )
            prob = cp.Problem(cp.Minimize(obj), [dq >= lo, dq <= hi])
            self._cvx = (prob, dq, J, e, wpref, w, lam, lo, hi)
        return self._cvx[0]

    def step(
        self,
        J: Array,
        e: Array,
        q: Array,
        lower: Array,
        upper: Array,
        max_step: float,
        damping: float,
        pref: Array | None = None,
        pref_weight: float = 0.0,
        closed_form: bool = True,
    ) -> QPSolution:
        """One QP step. When the unconstrained minimizer (a damped least-squares step) lies
        inside the bounds it is the QP's solution: returned without a solver call."""
        qp = self._qp
        W = pref_weight if pref is not None else 0.0
        if closed_form and self.options.direct_qp:
            H = J.T @ J + (damping + W) * np.eye(self.dof)
            dq = np.linalg.solve(H, J.T @ e + (W * pref if pref is not None else 0.0))
            if np.all(dq >= np.maximum(lower - q, -max_step)) and np.all(
                dq <= np.minimum(upper - q, max_step)
            ):
                return QPSolution(
                    np.asarray(dq, dtype=np.float64),
                    np.zeros(self.dof),
                    SolveInfo(SolveStatus.OPTIMAL, "closed-form"),
                )
        qp.set_p(self._P, 2 * (J.T @ J + (damping + W) * np.eye(self.dof)))
        qp.q[:] = -2 * (J.T @ e + (W * pref if pref is not None else 0.0))
        qp.l[:] = np.maximum(lower - q, -max_step)
        qp.u[:] = np.minimum(upper - q, max_step)
        if self.options.direct_qp:
            return qp.solve(self.options)
        prob = self.build_cvxpy()
        assert self._cvx is not None
        _, dq, Jp, ep, pp, wp, lp, lo, hi = self._cvx
        Jp.value, ep.value = J, e
        pp.value = W * pref if pref is not None else np.zeros(self.dof)
        wp.value, lp.value = W, damping
        lo.value, hi.value = qp.l.copy(), qp.u.copy()
        info = solve_cvxpy(prob, self.options)
        x = (
            np.asarray(dq.value, float)
            if info.status.usable and dq.value is not None
            else np.full(self.dof, np.nan)
        )
        return QPSolution(x, np.full(self.dof, np.nan), info)

    def run(
        self,
        q0: ArrayLike,
        lower: Array,
        upper: Array,
        evaluate: Callable[[Array], tuple[Array, Array]],
        tol: float,
        max_iterations: int,
        max_step: float,
        damping: float,
        preference: Callable[[Array, Array], Array] | None = None,
        pref_weight: float = 1.0,
        pref_iterations: int = 10,
    ) -> tuple[Array, Array, int, SolveInfo]:
        """Iterate the QP. The preference acts in the first ``pref_iterations`` only; pure
        tracking then removes the drift its (null-space, first-order) steps leave."""
        q = np.clip(np.asarray(q0, float), lower, upper)
        info = SolveInfo(SolveStatus.OPTIMAL, self.options.solver)
        e, J = evaluate(q)
        it = 0
        for it in range(1, max_iterations + 1):
            pref = preference(q, J) if preference is not None and it <= pref_iterations else None
            if pref is not None and np.linalg.norm(pref) < 1e-9:
                pref = None
            if np.linalg.norm(e) <= tol and pref is None:
                break
            sol = self.step(J, e, q, lower, upper, max_step, damping, pref, pref_weight)
            info = sol.info
            if not info.status.usable:
                break
            dq = sol.x
            q = np.clip(q + dq, lower, upper)
            e, J = evaluate(q)
            if pref is None and np.linalg.norm(dq) < 1e-12:
                break  # stalled: a joint limit or a singularity holds the tip off target
        return q, e, it, info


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
        return x - finger.fingertip(q), finger.jacobian(q)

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

    best = None
    starts = [arm.nominal if q0 is None else np.asarray(q0, float)]
    rng = np.random.default_rng(0)
    for _ in range(4):  # a few restarts: Newton from one seed can stall at a joint limit
        starts.append(arm.lower + rng.uniform(0.2, 0.8, arm.dof) * (arm.upper - arm.lower))
    for start in starts:
        q, e, it, info = ik.run(
            start, arm.lower, arm.upper, evaluate, tol, max_iterations, max_step, 1e-6
        )
        ep, er = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        res = _result(q, ep, er, ep <= tol * 10 and er <= tol * 10, it, info)
        if res.converged:
            return res
        if best is None or ep + er < best.position_error + best.rotation_error:
            best = res
    assert best is not None
    return best


def _result(q: Array, ep: float, er: float, ok: bool, it: int, info: SolveInfo) -> IKResult:
    if ok:
        status = "converged"
    elif not info.status.usable:
        status = "error"
    else:
        status = "unreachable"
    return IKResult(q, ok, status, ep, er, it, info)


def rotation_vector(R: ArrayLike) -> Array:
    """The axis-angle vector of a rotation matrix (log map), robust near pi."""
    R = np.asarray(R, float)
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    th = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-8:
        return 0.5 * w
    if np.pi - th < 1e-6:
        B = (R + np.eye(3)) / 2
        axis = B[:, int(np.argmax(np.diag(B)))]
        axis = axis / np.linalg.norm(axis)
        return th * axis
    return th * w / (2 * np.sin(th))

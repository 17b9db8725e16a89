"""The task error's derivative with respect to the hand twist (the Hand Prerogative's one-QP
task step).

The sites stay where they are on the object while the hand frame moves by the twist
xi = (v, w) (palm frame, T_world_palm' = T_world_palm exp(xi)), so the contacts' wrench
matrices do not change: only the capability sets do, through the palm's orientation
(R_object_palm' = R_object_palm exp([w]x)) and each finger's joints, which follow the
fingertip's palm-frame displacement dp_i = M_i xi (``hand_step.fingertip_motion``) by the
minimum-norm differential IK dq_i = J_i^+ M_i xi.

The task-error SOCP separates per task wrench k, so by the envelope theorem, with z the
duals of contact i's capability rows (s = b - A x in its cone) and f_i^k its forces:

* ellipsoid ||A_i f|| <= 1, rows s = (1, A_i f): d||e_k|| = -z_1:4' dA_i f, and with the
  complementarity z_1:4 = -z_0 A_i f of a binding set, (z_0 / 2) f' dQ_i f with
  Q_i = A_i' A_i (free of the principal directions' signs and order);
* torque polytope |B_i f| <= b_i, rows (b - B f, b + B f):
  d||e_k|| = -z_+' (db - dB f) - z_-' (db + dB f);

and d||E|| = sum_k (||e_k|| / ||E||) d||e_k||. The capability data's derivatives along
the joints are forward differences over one batched kinematics pass per finger (no solve).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robot_models.arrays import Array
from robot_models.conditioning import joint_limit_weight
from robot_models.contact import PointContact
from robot_models.hand import Finger
from robot_models.transforms import rotation_about, skew
from solvers.errors import SubproblemError
from solvers.subproblems.contact_system import MIN_AXIS, torque_polytope
from solvers.subproblems.task_error import TaskErrorResult

STEP_Q = 1e-6  # [rad] forward-difference step along each joint
STEP_W = 1e-6  # [rad] forward-difference step of the palm's rotation
# the palm's rotations by STEP_W about each of its axes
_ROTATIONS = tuple(rotation_about(np.eye(3)[a], STEP_W) for a in range(3))


@dataclass(frozen=True)
class CapabilityDerivative:
    """Per twist axis j (6) and contact i: dQ_i/dxi_j (ellipsoid, ``d_quad`` (6, n, 3, 3)) or
    dB_i/dxi_j, db_i/dxi_j (torque, ``d_rows[i]`` (6, r_i, 3), ``d_bounds[i]`` (6, r_i))."""

    kind: str
    d_quad: Array
    d_rows: tuple[Array, ...] = ()
    d_bounds: tuple[Array, ...] = ()


def following_joints(finger: Finger, q: Array, tip_palm: Array) -> Array:
    """L (dof, 6): the finger's joint motion per unit hand twist, dq = J^+ M xi."""
    J = finger.jacobian(q)
    M = np.hstack([-np.eye(3), skew(tip_palm)])
    return np.asarray(np.linalg.pinv(J) @ M)


def capability_derivative(
    contacts: Sequence[PointContact],
    fingers: Sequence[Finger],
    joints: Sequence[Array],
    R_object_palm: Array,
    f_max: float,
    sigma_refs: Sequence[float],
    kind: str = "ellipsoid",
) -> CapabilityDerivative:
    """The derivative of ``contact_system.fingertip_system``'s capability data with respect
    to the hand twist, the fingers following by the minimum-norm differential IK."""
    dQ = np.zeros((6, len(contacts), 3, 3))
    dB, db = [], []
    for i, (c, f, q, ref) in enumerate(zip(contacts, fingers, joints, sigma_refs, strict=True)):
        q = np.asarray(q, float)
        Qs = np.vstack([q, q + STEP_Q * np.eye(f.dof)])  # (1 + dof, dof)
        tips, Js = f.batch(Qs)
        L = np.linalg.pinv(Js[0]) @ np.hstack([-np.eye(3), skew(tips[0])])  # (dof, 6)
        F = c.force_frame
        if kind == "ellipsoid":
            # semi-axes f_max W sigma / sigma_ref, clipped at MIN_AXIS f_max
            axes = _ellipsoid_axes(Js, Qs, f, f_max / ref, f_max)
            Xq = _ellipsoid_Q(axes, R_object_palm, F)
            # the joints as they are, the hand rotated about each axis
            at_q = (axes[0][:1], np.repeat(axes[1][:1], len(_ROTATIONS), axis=0))
            Xw = _ellipsoid_Q(at_q, R_object_palm @ np.stack(_ROTATIONS), F)
            d_q = (Xq[1:] - Xq[0]) / STEP_Q  # (dof, 3, 3)
            d_w = (Xw - Xq[0]) / STEP_W  # (3, 3, 3)
            dQ[:, i] = np.einsum("lab,lj->jab", d_q, L)
            dQ[3:, i] += d_w
        elif kind == "torque":
            W = joint_limit_weight(Qs, f.nominal, f.lower, f.upper)
            tau = f_max * ref
            Bs = np.stack([torque_polytope(J, 1.0, R_object_palm, c, tau)[0] for J in Js])
            bs = np.maximum(W, 0.0)[:, None] * tau * np.ones((1, Bs.shape[1]))
            Bw = np.stack(
                [torque_polytope(Js[0], 1.0, R_object_palm @ R, c, tau)[0] for R in _ROTATIONS]
            )
            dBi = np.einsum("lab,lj->jab", (Bs[1:] - Bs[0]) / STEP_Q, L)
            dBi[3:] += (Bw - Bs[0]) / STEP_W
            dbi = np.einsum("la,lj->ja", (bs[1:] - bs[0]) / STEP_Q, L)
            dB.append(dBi)
            db.append(dbi)
        else:
            raise SubproblemError(f"unknown capability kind {kind!r}")
    return CapabilityDerivative(kind, dQ, tuple(dB), tuple(db))


def _ellipsoid_axes(
    J: Array, Q: Array, finger: Finger, a_scale: float, f_max: float
) -> tuple[Array, Array]:
    """The weighted-PCA ellipsoids (``contact_system.ellipsoid_from_pcas``) of Jacobians
    J (N, 3, n) at joints Q (N, n), palm frame: their directions U (N, 3, 3), a zero singular
    value's column zeroed (it bounds nothing), and 1 / a^2 (N, 3) of their semi-axes."""
    U, s, _ = np.linalg.svd(J)
    sigma = np.zeros((J.shape[0], 3))
    sigma[:, : s.shape[1]] = s
    w = joint_limit_weight(np.atleast_2d(Q), finger.nominal, finger.lower, finger.upper)
    a = np.maximum(a_scale * np.maximum(w, 0.0)[:, None] * sigma, MIN_AXIS * f_max)
    return U * (sigma > 0)[:, None, :], 1.0 / a**2


def _ellipsoid_Q(axes: tuple[Array, Array], R_op: Array, F: Array) -> Array:
    """Q = A' A of the ellipsoids ``axes`` in the contact's force coordinates:
    F' R U diag(1 / a^2) U' R' F."""
    U, inv_a2 = axes  # (N or 1, 3, 3), (N, 3); R_op (3, 3) or (N, 3, 3)
    V = R_op @ U
    P = np.einsum("nij,nj,nkj->nik", V, inv_a2, V)
    return np.asarray(F.T @ P @ F)


def twist_gradient(error: TaskErrorResult, deriv: CapabilityDerivative) -> Array:
    """d||E|| / dxi (6,): the task error's gradient with respect to the hand twist, from the
    SOCP's capability duals (zero when the error is zero or no capability set binds)."""
    if error.model != "socp" or not error.capability_duals:
        raise SubproblemError("the twist gradient needs the SOCP model's capability duals")
    if error.error <= 0:
        return np.zeros(6)
    w = np.linalg.norm(error.residuals, axis=1) / error.error  # (K,)
    g = np.zeros(6)
    for k, duals in enumerate(error.capability_duals):
        if w[k] == 0:
            continue
        for i, z in enumerate(duals):
            f = error.forces[k, i]
            if deriv.kind == "ellipsoid":
                if z[0] <= 0:
                    continue
                g += w[k] * 0.5 * z[0] * np.einsum("a,jab,b->j", f, deriv.d_quad[:, i], f)
            else:
                r = len(z) // 2
                zp, zm = z[:r], z[r:]
                dBf = deriv.d_rows[i] @ f  # (6, r)
                g -= w[k] * ((deriv.d_bounds[i] - dBf) @ zp + (deriv.d_bounds[i] + dBf) @ zm)
    return g

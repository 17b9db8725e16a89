"""The grasp's stiffness: how the contact forces change when the held object is pushed.

Each contact i is held with a stiffness K_i (3 x 3, contact coordinates (f_n, f_1, f_2)): a
displacement d_i of its contact point changes its force by K_i d_i. A small rigid twist xi
of the object (object frame, about its centre; the rotation part in the units of G's torque
rows) displaces contact i by G_i' xi, so an extra load dw that the fingers must exert moves
the object by xi = K_g^+ dw, with the grasp stiffness K_g = sum_i G_i K_i G_i', and changes
contact i's force by dF_i = K_i G_i' xi (Cutkosky and Kao's grasp stiffness, with the
fingers' own Cartesian stiffness standing for the joint and structural terms). These are
the increments a grip must absorb inside its friction cones to hold through the push.

The split does not depend on the torque scale of G (the twist's rotation scales inversely)
nor on a common factor of the K_i. Where K_g is singular (two point contacts: the rotation
about their line is free) a load with a part outside its range cannot be resisted at all:
``residual`` reports the part of each load the increments do not balance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.subproblems.contact_system import ContactSystem

RANK_TOLERANCE = 1e-9  # relative to K_g's largest eigenvalue: below it a direction is free


@dataclass(frozen=True)
class StiffnessResponse:
    """Per load j and contact i the force increment dF_ij (contact coordinates [N])."""

    increments: Array  # (J, n, 3)
    twists: Array  # (J, 6) the object's small displacement per load (object frame)
    residual: Array  # (J,) ||dw_j - sum_i G_i dF_ij|| / ||dw_j|| (0 where balanced)

    @property
    def balanced(self) -> bool:
        """Whether the stiffness resists every load (each is balanced by its increments)."""
        return bool(np.all(self.residual <= 1e-6))


def contact_stiffnesses(k_normal: ArrayLike, k_tangent: ArrayLike) -> Array:
    """K_i = diag(k_n,i, k_t,i, k_t,i) [N/m] in contact coordinates: the packet stiffness
    k_n n n' + k_t (I - n n') seen from the contact frame (n, t_1, t_2)."""
    kn = np.atleast_1d(np.asarray(k_normal, float))
    kt = np.atleast_1d(np.asarray(k_tangent, float))
    if kn.shape != kt.shape or not (np.all(kn > 0) and np.all(kt > 0)):
        raise SubproblemError("stiffnesses must be positive, one normal and tangent per contact")
    K = np.zeros((kn.size, 3, 3))
    K[:, 0, 0], K[:, 1, 1], K[:, 2, 2] = kn, kt, kt
    return K


def grasp_stiffness(system: ContactSystem, stiffness: ArrayLike) -> Array:
    """K_g = sum_i G_i K_i G_i' (6 x 6, symmetric positive semidefinite)."""
    K = _checked(system, stiffness)
    return np.asarray(np.einsum("iab,ibc,idc->ad", system.G, K, system.G))


def stiffness_response(
    system: ContactSystem, stiffness: ArrayLike, loads: ArrayLike
) -> StiffnessResponse:
    """The force increments of every load in ``loads`` (J, 6): what the contacts' stiffness
    makes them exert when the object moves until the load dw_j is balanced."""
    K = _checked(system, stiffness)
    W = np.atleast_2d(np.asarray(loads, float))
    if W.ndim != 2 or W.shape[1] != 6 or not np.all(np.isfinite(W)):
        raise SubproblemError("loads must be (J, 6) finite wrenches")
    Kg = grasp_stiffness(system, K)
    evals, evecs = np.linalg.eigh(0.5 * (Kg + Kg.T))
    keep = evals > RANK_TOLERANCE * max(float(evals[-1]), 1e-300)
    inv = (evecs[:, keep] / evals[keep]) @ evecs[:, keep].T  # K_g^+
    twists = W @ inv  # xi_j = K_g^+ dw_j (K_g symmetric)
    # dF_ij = K_i G_i' xi_j
    increments = np.einsum("iab,icb,jc->jia", K, system.G, twists)
    balanced = np.einsum("iab,jib->ja", system.G, increments)
    size = np.linalg.norm(W, axis=1)
    residual = np.linalg.norm(W - balanced, axis=1) / np.where(size > 0, size, 1.0)
    return StiffnessResponse(increments, twists, residual)


def _checked(system: ContactSystem, stiffness: ArrayLike) -> Array:
    K = np.asarray(stiffness, float)
    if K.shape != (system.n, 3, 3) or not np.all(np.isfinite(K)):
        raise SubproblemError(f"one 3 x 3 stiffness per contact, got shape {K.shape}")
    return K

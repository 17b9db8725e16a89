"""The point-contact-with-friction object model (paper 2.2.1).

A contact at surface point p with outward normal n transmits a force into the object,
f = f_n (-n) + f_1 t1 + f_2 t2, inside the friction cone ||(f_1, f_2)|| <= mu f_n. Its
wrench about the object's centre (the object-frame origin) is [f; (p x f) / L], L being
the torque scale [m] that makes torques comparable with forces.

The paper represents the contact by "a unit normal force and scaled (by the static
coefficient of friction) tangential forces": the columns -n, mu t1, mu t2. In those
coordinates alpha = (alpha_n, alpha_1, alpha_2) the cone is the unit second-order cone
||(alpha_1, alpha_2)|| <= alpha_n. The model's wrench basis is the orthonormal basis of the
span of those three unit-force wrenches, with the singular values as magnitudes, and the
derivative wrenches are the rates of the wrench matrix as the contact migrates along t1
and t2 (or along the surface coordinates u, v).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.errors import ShapeError
from robot_models.surfaces.base import SurfacePoint
from robot_models.transforms import skew


def wrench_of(force: Array, point: Array, torque_scale: float) -> Array:
    """[f; (p x f) / L] of forces (..., 3) at points (..., 3)."""
    return np.concatenate([force, np.cross(point, force) / torque_scale], axis=-1)


@dataclass(frozen=True)
class WrenchBasis:
    """Orthonormal basis (6, r) of a contact's wrench space, with magnitudes (r,)."""

    basis: Array
    magnitudes: Array


class PointContact:
    """Point contact with friction at one surface point; all wrenches in the object frame."""

    def __init__(self, point: SurfacePoint, friction: float, torque_scale: float) -> None:
        mu = float(friction)
        if not np.isfinite(mu) or mu < 0:
            raise ShapeError(f"friction must be finite and >= 0, got {friction!r}")
        L = float(torque_scale)
        if not np.isfinite(L) or L <= 0:
            raise ShapeError(f"torque_scale must be finite and > 0, got {torque_scale!r}")
        self.point = point
        self.friction = mu
        self.torque_scale = L

    @property
    def force_frame(self) -> Array:
        """(3, 3) columns -n, t1, t2: force = force_frame @ (f_n, f_1, f_2)."""
        sp = self.point
        R = np.empty((3, 3))  # np.column_stack's array, without its conversions
        R[:, 0] = -sp.normal
        R[:, 1] = sp.t1
        R[:, 2] = sp.t2
        return R

    def _wrench_matrix(self, R: Array) -> Array:
        return np.vstack([R, skew(self.point.position) @ R / self.torque_scale])

    @property
    def wrench_matrix(self) -> Array:
        """G (6, 3): wrench = G @ (f_n, f_1, f_2) for the force's contact coordinates [N]."""
        return self._wrench_matrix(self.force_frame)

    @property
    def scaling(self) -> Array:
        """diag(1, mu, mu): the paper's unit normal and friction-scaled tangential forces."""
        return np.diag([1.0, self.friction, self.friction])

    @property
    def unit_wrenches(self) -> Array:
        """(6, 3): the paper's force system -n, mu t1, mu t2 as wrenches (G @ scaling)."""
        return self.wrench_matrix @ self.scaling

    def wrench_basis(self, tol: float = 1e-12) -> WrenchBasis:
        """Orthonormal basis of span(unit_wrenches) with the singular values as magnitudes.

        The rank is 3 for mu > 0 and 1 for mu = 0 (a frictionless contact pushes only).
        """
        U, s, _ = np.linalg.svd(self.unit_wrenches, full_matrices=False)
        r = int(np.sum(s > tol * max(1.0, s[0])))
        return WrenchBasis(U[:, :r], s[:r])

    def cone_edges(self, edges: int = 8) -> Array:
        """(3, k) unit-normal-force edges of the linearized friction pyramid, contact coords."""
        if edges < 3:
            raise ShapeError(f"a friction pyramid needs at least 3 edges, got {edges}")
        phi = 2 * np.pi * np.arange(edges) / edges
        return np.vstack([np.ones(edges), self.friction * np.cos(phi), self.friction * np.sin(phi)])

    def edge_wrenches(self, edges: int = 8) -> Array:
        """(6, k) wrenches of the pyramid's edges (each with unit normal force)."""
        return self.wrench_matrix @ self.cone_edges(edges)

    def pyramid_inequalities(self, edges: int = 8) -> Array:
        """A (k, 3) with A @ f <= 0 the linearized pyramid, inscribed in the exact cone.

        Face j bounds the tangential force along the face's normal direction
        (cos phi_j, sin phi_j) with phi_j midway between edges: f . that <= mu cos(pi/k) f_n.
        """
        if edges < 3:
            raise ShapeError(f"a friction pyramid needs at least 3 edges, got {edges}")
        phi = 2 * np.pi * (np.arange(edges) + 0.5) / edges
        return np.column_stack(
            [-self.friction * np.cos(np.pi / edges) * np.ones(edges), np.cos(phi), np.sin(phi)]
        )

    def in_cone(self, f: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether contact-coordinate force f lies in the exact friction cone."""
        f = np.asarray(f, dtype=float)
        return bool(f[0] >= -tol and np.hypot(f[1], f[2]) <= self.friction * f[0] + tol)

    def derivative_wrench_matrices(self) -> Array:
        """(2, 6, 3): dG/ds_k as the contact moves a unit distance along t_k (k = 1, 2).

        The point moves by t_k, the normal by dn_ds[k], the tangent frame by its rates.
        """
        sp = self.point
        R = self.force_frame
        out = np.empty((2, 6, 3))
        for k, t in enumerate((sp.t1, sp.t2)):
            dR = np.column_stack([-sp.dn_ds[k], sp.dt1_ds[k], sp.dt2_ds[k]])
            out[k, :3] = dR
            out[k, 3:] = (skew(t) @ R + skew(sp.position) @ dR) / self.torque_scale
        return out

    def derivative_wrenches_uv(self) -> Array:
        """(2, 6, 3): dG/du and dG/dv, the paper's derivative wrenches along u, v."""
        sp = self.point
        if sp.dp_duv is None:
            raise ShapeError("this surface has no (u, v) coordinates")
        dG = self.derivative_wrench_matrices()
        coeff = sp.dp_duv @ sp.tangents.T  # (2, 2): dp/du_j = sum_k coeff[j, k] t_k
        return np.einsum("jk,kab->jab", coeff, dG)

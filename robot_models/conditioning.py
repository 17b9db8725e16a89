"""The paper's kinematic conditioning measures (section 2.2.2).

For a Jacobian J (m x n) with SVD J = U Sigma V^T, the Principally Conditioned Axes are the
columns sigma_i u_i. They are weighted by the joint-limit coefficient

    W(theta) = prod_j cos(2 pi ((theta_j - theta_nom,j) / (theta_max,j - theta_min,j))^2)

exactly as the paper writes it, and the weighted manipulability index is W * prod sigma_i,
proportional to the volume the weighted axes span. With theta_nom at mid-range, W is 1 at
the nominal configuration, falls smoothly and reaches 0 at both joint limits. With an
off-centre nominal the formula is kept as written: W reaches 0 where
|theta - theta_nom| = range / 2 and is negative beyond it, which the index then ranks below
every configuration with W > 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array


def joint_limit_weight(
    theta: ArrayLike, theta_nom: ArrayLike, theta_min: ArrayLike, theta_max: ArrayLike
) -> Array:
    """W(theta) of the paper; theta may be (n,) or (N, n), giving a scalar or (N,) array."""
    theta = np.asarray(theta, dtype=float)
    x = (theta - np.asarray(theta_nom, float)) / (
        np.asarray(theta_max, float) - np.asarray(theta_min, float)
    )
    return np.asarray(np.prod(np.cos(2.0 * np.pi * x**2), axis=-1))


def principal_axes(J: ArrayLike) -> tuple[Array, Array]:
    """Singular values sigma (m,) and the Principally Conditioned Axes (m, m), columns sigma_i u_i.

    J may be (m, n) or a stack (N, m, n). For n < m the missing singular values are 0.
    """
    J = np.asarray(J, dtype=float)
    U, s, _ = np.linalg.svd(J, full_matrices=True)
    m = J.shape[-2]
    sigma = np.zeros((*J.shape[:-2], m))
    sigma[..., : s.shape[-1]] = s
    return sigma, U * sigma[..., None, :]


def manipulability_index(sigma: ArrayLike, weight: ArrayLike) -> Array:
    """The weighted index W * prod sigma_i."""
    return np.asarray(np.asarray(weight) * np.prod(np.asarray(sigma), axis=-1))


@dataclass(frozen=True)
class Conditioning:
    """Conditioning of a finger (3 x n Jacobian) or an arm (6 x n) at one configuration."""

    singular_values: Array  # (m,) sigma_1 >= ... >= sigma_m
    axes: Array  # (m, m) PCAs: column i is sigma_i u_i
    weight: float  # W(theta)
    index: float  # W * prod sigma_i

    @property
    def weighted_axes(self) -> Array:
        """The weighted PCAs W sigma_i u_i (columns)."""
        return self.weight * self.axes

    @property
    def directions(self) -> Array:
        """The unit principal directions u_i (columns)."""
        s = np.where(self.singular_values > 0, self.singular_values, 1.0)
        return np.asarray(self.axes / s)

    @property
    def isotropy(self) -> float:
        """sigma_min / sigma_max, 1 for an isotropic finger, 0 at a singularity."""
        top = float(self.singular_values[0])
        return float(self.singular_values[-1]) / top if top > 0 else 0.0


def conditioning(
    J: ArrayLike,
    theta: ArrayLike,
    theta_nom: ArrayLike,
    theta_min: ArrayLike,
    theta_max: ArrayLike,
) -> Conditioning:
    """All the paper's measures of one Jacobian at one configuration."""
    sigma, axes = principal_axes(J)
    w = float(joint_limit_weight(theta, theta_nom, theta_min, theta_max))
    return Conditioning(
        singular_values=sigma,
        axes=axes,
        weight=w,
        index=float(manipulability_index(sigma, w)),
    )

"""An ellipsoid with semi-axes (a, b, c) along the object's x, y, z axes.

Coordinates as the sphere's: p = (a cos v cos u, b cos v sin u, c sin v). The closest point
solves the Lagrange condition p_i = a_i^2 x_i / (a_i^2 + t) for the unique root of a
monotone function (after D. Eberly, "Distance from a point to an ellipse, an ellipsoid, or
a hyperellipsoid"), for points inside and outside alike.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from robot_models.arrays import Array
from robot_models.errors import ShapeError
from robot_models.surfaces.base import Surface, positive


class Ellipsoid(Surface):
    kind = "ellipsoid"
    has_coordinates = True

    def __init__(self, semi_axes: ArrayLike, pose: ArrayLike | None = None) -> None:
        super().__init__(pose)
        axes = np.asarray(semi_axes, dtype=float).reshape(-1)
        if axes.shape != (3,):
            raise ShapeError(f"semi_axes must be 3 numbers, got {axes.tolist()}")
        self.semi_axes = np.array([positive(x, "semi_axes") for x in axes])
        self._D = 1.0 / self.semi_axes**2

    @property
    def bounding_radius(self) -> float:
        return float(self.semi_axes.max())

    def inside(self, x: ArrayLike) -> bool:
        return bool(np.sum(np.asarray(x, float) ** 2 * self._D) < 1.0)

    def _normal_and_S(self, p: Array) -> tuple[Array, Array]:
        g = p * self._D
        gn = float(np.linalg.norm(g))
        n = g / gn
        P = np.eye(3) - np.outer(n, n)
        return n, P @ np.diag(self._D) @ P / gn

    def _closest(self, x: Array) -> tuple[Array, Array, Array, str]:
        a2 = self.semi_axes**2
        m = int(np.argmin(self.semi_axes))
        y = x.copy()
        tiny = 1e-12 * float(self.semi_axes.max())
        if abs(y[m]) < tiny:  # keep the root bracketed; picks the +side of a symmetric tie
            y[m] = tiny if y[m] >= 0 else -tiny
        ay = self.semi_axes * y
        shift = a2 - a2[m]

        def G(s: float) -> float:  # s = a_m^2 + t > 0
            return float(np.sum((ay / (shift + s)) ** 2) - 1.0)

        s_lo = abs(ay[m]) / 2.0
        s_hi = a2[m] + float(self.semi_axes.max() * np.linalg.norm(y)) + tiny
        s = brentq(G, s_lo, s_hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
        p = a2 * y / (shift + s)
        p = p / np.sqrt(np.sum(p**2 * self._D))  # onto the surface to rounding error
        n, S = self._normal_and_S(p)
        return p, n, S, "surface"

    def _coordinates(self, p: Array, patch: str) -> tuple[float, float]:
        a, b, c = self.semi_axes
        return float(np.arctan2(p[1] / b, p[0] / a)), float(np.arcsin(np.clip(p[2] / c, -1, 1)))

    def _at(self, u: float, v: float) -> tuple[Array, Array, Array, str, Array, Array]:
        ax = self.semi_axes
        cu, su, cv, sv = np.cos(u), np.sin(u), np.cos(v), np.sin(v)
        p = ax * np.array([cv * cu, cv * su, sv])
        dp = np.array([ax * [-cv * su, cv * cu, 0.0], ax * [-sv * cu, -sv * su, cv]])
        n, S = self._normal_and_S(p)
        gn = float(np.linalg.norm(p * self._D))
        P = np.eye(3) - np.outer(n, n)
        dn = (P @ (dp * self._D).T).T / gn
        return p, n, S, "surface", dp, dn

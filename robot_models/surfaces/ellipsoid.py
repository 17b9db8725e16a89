"""An ellipsoid with semi-axes (a, b, c) along the object's x, y, z axes.

Coordinates as the sphere's: p = (a cos v cos u, b cos v sin u, c sin v). The closest point
solves the Lagrange condition p_i = a_i^2 x_i / (a_i^2 + t) for the unique root of a
monotone function (after D. Eberly, "Distance from a point to an ellipse, an ellipsoid, or
a hyperellipsoid"), for points inside and outside alike.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.errors import ShapeError
from robot_models.surfaces.base import Surface, positive

NEWTON_ITERATIONS = 100  # at most, for ``signed_distances`` (quadratic once near the root)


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
        from scipy.optimize import brentq  # here: scipy.optimize costs ~0.15 s at start-up

        s = brentq(G, s_lo, s_hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
        p = a2 * y / (shift + s)
        p = p / np.sqrt(np.sum(p**2 * self._D))  # onto the surface to rounding error
        n, S = self._normal_and_S(p)
        return p, n, S, "surface"

    def signed_distances(self, X: ArrayLike) -> Array:
        """``signed_distance`` of many object-frame points (N, 3) at once: the same root,
        found for all points together by Newton's method from the left of it (G is convex
        and decreasing there, so the iterates rise to the root without overshooting)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.ndim != 2 or X.shape[1] != 3:
            raise ShapeError(f"points must be (N, 3), got {X.shape}")
        if len(X) == 0:
            return np.zeros(0)
        a2 = self.semi_axes**2
        m = int(np.argmin(self.semi_axes))
        Y = X.copy()
        tiny = 1e-12 * float(self.semi_axes.max())
        small = np.abs(Y[:, m]) < tiny
        Y[small, m] = np.where(Y[small, m] >= 0, tiny, -tiny)
        AY2 = (self.semi_axes * Y) ** 2
        shift = a2 - a2[m]
        # Left of the root: each term (a_i y_i / (shift_i + s))^2 is 1 at s = |a_i y_i| - shift_i
        # and the sum is >= 3 at |a_m y_m| / 2, so G >= 0 at the largest of these.
        s = np.maximum(np.sqrt(AY2[:, m]) / 2.0, (np.sqrt(AY2) - shift).max(axis=1))
        for _ in range(NEWTON_ITERATIONS):
            Q = AY2 / (shift + s[:, None]) ** 2
            G = Q.sum(axis=1) - 1.0
            dG = -2.0 * (Q / (shift + s[:, None])).sum(axis=1)
            step = -G / dG
            s = s + step
            if np.all(np.abs(step) <= 4 * np.finfo(float).eps * s):
                break
        P = a2 * Y / (shift + s[:, None])
        P = P / np.sqrt(np.sum(P**2 * self._D, axis=1))[:, None]  # onto the surface
        d = np.linalg.norm(X - P, axis=1)
        inside = np.sum(X**2 * self._D, axis=1) < 1.0
        return np.where(inside, -d, d)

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

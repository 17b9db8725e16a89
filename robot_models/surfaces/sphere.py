"""A sphere of radius r about the object origin; coordinates u = azimuth, v = elevation."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.surfaces.base import Surface, positive


class Sphere(Surface):
    kind = "sphere"
    has_coordinates = True

    def __init__(self, radius: float, pose: ArrayLike | None = None) -> None:
        super().__init__(pose)
        self.radius = positive(radius, "radius")

    @property
    def bounding_radius(self) -> float:
        return self.radius

    def inside(self, x: ArrayLike) -> bool:
        return bool(np.linalg.norm(np.asarray(x, float)) < self.radius)

    def signed_distances(self, X: ArrayLike) -> Array:
        """|x| - r for many points."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return np.asarray(np.linalg.norm(X, axis=1) - self.radius)

    def _closest(self, x: Array) -> tuple[Array, Array, Array, str]:
        d = float(np.linalg.norm(x))
        n = x / d if d > 0 else np.array([1.0, 0.0, 0.0])
        return self.radius * n, n, (np.eye(3) - np.outer(n, n)) / self.radius, "surface"

    def _coordinates(self, p: Array, patch: str) -> tuple[float, float]:
        n = p / self.radius
        return float(np.arctan2(n[1], n[0])), float(np.arcsin(np.clip(n[2], -1.0, 1.0)))

    def _at(self, u: float, v: float) -> tuple[Array, Array, Array, str, Array, Array]:
        r = self.radius
        cu, su, cv, sv = np.cos(u), np.sin(u), np.cos(v), np.sin(v)
        n = np.array([cv * cu, cv * su, sv])
        dn = np.array([[-cv * su, cv * cu, 0.0], [-sv * cu, -sv * su, cv]])
        return r * n, n, (np.eye(3) - np.outer(n, n)) / r, "surface", r * dn, dn

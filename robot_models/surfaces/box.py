"""A box with rounded edges: the points within ``edge_radius`` of an inner box.

Half extents e (the outer box), edge radius rho with 0 < rho <= min(e). Its signed
distance is exact: outside the inner box (half extents e - rho) the closest surface point is
q + rho (x - q)/|x - q| with q the clamp of x into the inner box; inside it, the nearest face.
Faces are flat, edges are cylinders and corners spheres of radius rho, so the surface is
smooth (C1) everywhere. It has no global surface coordinates.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.errors import ShapeError
from robot_models.surfaces.base import Surface, positive

_PATCH = {1: "face", 2: "edge", 3: "corner"}


class RoundedBox(Surface):
    kind = "box"

    def __init__(
        self, half_extents: ArrayLike, edge_radius: float, pose: ArrayLike | None = None
    ) -> None:
        super().__init__(pose)
        e = np.asarray(half_extents, dtype=float).reshape(-1)
        if e.shape != (3,):
            raise ShapeError(f"half_extents must be 3 numbers, got {e.tolist()}")
        self.half_extents = np.array([positive(x, "half_extents") for x in e])
        self.edge_radius = positive(edge_radius, "edge_radius")
        if self.edge_radius > self.half_extents.min():
            raise ShapeError(
                f"edge_radius {edge_radius} exceeds the smallest half extent "
                f"{self.half_extents.min()}"
            )
        self._inner = self.half_extents - self.edge_radius

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self._inner) + self.edge_radius)

    def inside(self, x: ArrayLike) -> bool:
        x = np.asarray(x, float)
        q = np.clip(x, -self._inner, self._inner)
        return bool(np.linalg.norm(x - q) < self.edge_radius)

    def signed_distances(self, X: ArrayLike) -> Array:
        """``signed_distance`` of many object-frame points (N, 3) at once, in closed form:
        with o = |x| - (e - rho), the distance to the inner box ||max(o, 0)|| outside it
        (and max_k o_k <= 0 inside it), less rho."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.ndim != 2 or X.shape[1] != 3:
            raise ShapeError(f"points must be (N, 3), got {X.shape}")
        over = np.abs(X) - self._inner
        outside = np.linalg.norm(np.maximum(over, 0.0), axis=1)
        return np.asarray(outside + np.minimum(over.max(axis=1), 0.0) - self.edge_radius)

    def _closest(self, x: Array) -> tuple[Array, Array, Array, str]:
        c, rho = self._inner, self.edge_radius
        over = np.abs(x) - c
        if np.any(over > 0):
            q = np.clip(x, -c, c)
            d = x - q
            n = d / np.linalg.norm(d)
            clamped = over > 0
        else:  # inside the inner box: push out through the nearest face
            k = int(np.argmax(over))
            n = np.zeros(3)
            n[k] = 1.0 if x[k] >= 0 else -1.0
            q = x.copy()
            q[k] = n[k] * c[k]
            clamped = np.zeros(3, dtype=bool)
            clamped[k] = True
        S = (np.diag(clamped.astype(float)) - np.outer(n, n)) / rho
        return q + rho * n, n, S, _PATCH[int(clamped.sum())]

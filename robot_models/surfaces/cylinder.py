"""A capped cylinder about the object's z axis (default: the paper's 4 in cylinder).

Coordinates: u = angle about z; v = height on the side (|v| <= h/2), continued over the
caps as h/2 + (r - rho) on the top and -(h/2 + r - rho) on the bottom, rho being the
distance from the axis, so (u, v) covers the whole surface continuously. The rim is a
sharp edge: a point whose nearest surface point is on the rim takes the side's normal if it
lies farther out radially than axially, else the cap's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.surfaces.base import Surface, positive

PAPER_RADIUS = 0.0508  # [m], the paper's 4 in diameter


class Cylinder(Surface):
    kind = "cylinder"
    has_coordinates = True

    def __init__(
        self, radius: float = PAPER_RADIUS, height: float = 0.2, pose: ArrayLike | None = None
    ) -> None:
        super().__init__(pose)
        self.radius = positive(radius, "radius")
        self.height = positive(height, "height")

    @property
    def bounding_radius(self) -> float:
        return float(np.hypot(self.radius, self.height / 2))

    def inside(self, x: ArrayLike) -> bool:
        x = np.asarray(x, float)
        return bool(np.hypot(x[0], x[1]) < self.radius and abs(x[2]) < self.height / 2)

    def signed_distances(self, X: ArrayLike) -> Array:
        """Closed form of ``signed_distance`` for many points: inside, max(rho - r, |z| - h/2);
        outside, the distance to the nearest of side, rim and caps."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        dr = np.hypot(X[:, 0], X[:, 1]) - self.radius
        dz = np.abs(X[:, 2]) - self.height / 2
        out = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
        inner = (dr <= 0) & (dz <= 0)
        out[inner] = np.maximum(dr, dz)[inner]
        return np.asarray(out)

    def _closest(self, x: Array) -> tuple[Array, Array, Array, str]:
        r, hh = self.radius, self.height / 2
        rho = float(np.hypot(x[0], x[1]))
        e = np.array([x[0] / rho, x[1] / rho, 0.0]) if rho > 0 else np.array([1.0, 0.0, 0.0])
        side_S = np.outer([-e[1], e[0], 0.0], [-e[1], e[0], 0.0]) / r
        cap_n = np.array([0.0, 0.0, 1.0 if x[2] >= 0 else -1.0])
        dr, dz = rho - r, abs(x[2]) - hh  # > 0: outside in that direction
        if dr <= 0 and dz <= 0:  # inside: nearest of side and caps
            if -dr <= -dz:
                return r * e + [0, 0, x[2]], e, side_S, "side"
            return np.array([x[0], x[1], cap_n[2] * hh]), cap_n, np.zeros((3, 3)), _cap(cap_n)
        p = np.array([min(rho, r) * e[0], min(rho, r) * e[1], np.clip(x[2], -hh, hh)])
        if dr >= dz:
            return p, e, side_S, "side"
        return p, cap_n, np.zeros((3, 3)), _cap(cap_n)

    def _coordinates(self, p: Array, patch: str) -> tuple[float, float]:
        u = float(np.arctan2(p[1], p[0]))
        if patch == "side":
            return u, float(p[2])
        rho = float(np.hypot(p[0], p[1]))
        s = self.height / 2 + (self.radius - rho)
        return u, s if patch == "top" else -s

    def _at(self, u: float, v: float) -> tuple[Array, Array, Array, str, Array, Array]:
        r, hh = self.radius, self.height / 2
        cu, su = np.cos(u), np.sin(u)
        e = np.array([cu, su, 0.0])
        et = np.array([-su, cu, 0.0])
        if abs(v) <= hh:
            dp = np.array([r * et, [0.0, 0.0, 1.0]])
            dn = np.array([et, np.zeros(3)])
            return r * e + [0, 0, v], e, np.outer(et, et) / r, "side", dp, dn
        sign = 1.0 if v > 0 else -1.0
        rho = max(r - (abs(v) - hh), 0.0)
        p = rho * e + [0.0, 0.0, sign * hh]
        n = np.array([0.0, 0.0, sign])
        dp = np.array([rho * et, -sign * e])
        return p, n, np.zeros((3, 3)), _cap(n), dp, np.zeros((2, 3))


def _cap(n: Array) -> str:
    return "top" if n[2] > 0 else "bottom"

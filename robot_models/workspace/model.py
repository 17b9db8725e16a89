"""The workspace model itself: reachable bins, their best configurations, the smoothed
field and its gradient, seeds and lookups (paper 2.2.2).

f(x) = h^3 / ((2 pi)^1.5 s^3) sum_b m_b exp(-|x - c_b|^2 / 2 s^2), the binned index m_b
convolved with a Gaussian of width s = ``smoothing`` bins; it falls to 0 outside the
workspace.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from robot_models.arrays import Array, IntArray
from robot_models.fingertip_ik import reach_points
from robot_models.hand import Finger
from robot_models.memo import remember

FIELD_MEMO_SIZE = 8  # single points whose field and gradient a model remembers


@dataclass(frozen=True)
class LookupResult:
    """A configuration for a palm-frame target point."""

    q: Array
    reached: bool
    error: float  # [m] distance from the fingertip centre to the target
    index: float  # weighted manipulability at q


@dataclass(frozen=True)
class WorkspaceModel:
    """Per reachable bin: its integer coordinates, best configuration and best index."""

    finger: str
    resolution: float  # [m] bin edge
    bins: IntArray  # (K, 3) bin coordinates: bin = floor(p / resolution)
    configs: Array  # (K, n) [rad]
    index: Array  # (K,)
    smoothing: float  # [bins] width of the field's Gaussian
    build_time_s: float = 0.0  # [s]
    samples: int = 0
    _lut: dict[tuple[int, int, int], int] = field(default_factory=dict, repr=False, compare=False)
    _tree: cKDTree | None = field(default=None, repr=False, compare=False)
    _centres: Array | None = field(default=None, repr=False, compare=False)
    # The last few single points' (field, gradient): the planner asks again at a fingertip
    # it has just asked about (a hand move's score, then the next step's reach).
    _memo: dict[bytes, tuple[Array, Array]] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self._lut:
            self._lut.update({_key(b): i for i, b in enumerate(self.bins)})

    @property
    def centres(self) -> Array:
        """(K, 3) palm-frame centres of the reachable bins [m] (read-only, made once)."""
        c = self._centres
        if c is None:
            c = np.asarray((self.bins + 0.5) * self.resolution, dtype=np.float64)
            c.setflags(write=False)
            object.__setattr__(self, "_centres", c)
        return c

    def bin_of(self, point: ArrayLike) -> tuple[int, int, int]:
        """Integer coordinates of the bin holding a palm-frame point [m]."""
        return _key(np.floor(np.asarray(point, float) / self.resolution).astype(int))

    def row(self, point: ArrayLike) -> int | None:
        """Row of the bin holding ``point``, or None when that bin is unreachable."""
        return self._lut.get(self.bin_of(point))

    def best(self, point: ArrayLike) -> tuple[Array, float] | None:
        """The recorded best configuration of the point's bin and its index, or None."""
        i = self.row(point)
        return None if i is None else (self.configs[i].copy(), float(self.index[i]))

    def reachable(self, point: ArrayLike) -> bool:
        return self.row(point) is not None

    def _kernel(self, points: Array) -> tuple[Array, Array, float]:
        s = self.smoothing * self.resolution
        d: Array = points[:, None, :] - self.centres[None, :, :]  # (N, K, 3)
        k = np.exp(-np.sum(d * d, axis=-1) / (2 * s * s))
        c = self.resolution**3 / ((2 * np.pi) ** 1.5 * s**3)
        return d, k, c

    def field(self, points: ArrayLike) -> Array:
        """Smoothed index at palm-frame points (N, 3) [m] -> (N,)."""
        _, k, c = self._kernel(np.atleast_2d(np.asarray(points, float)))
        return np.asarray(c * (k @ self.index))

    def gradient(self, points: ArrayLike) -> Array:
        """Analytic gradient (N, 3) of ``field`` [index / m]."""
        d, k, c = self._kernel(np.atleast_2d(np.asarray(points, float)))
        return self._gradient(d, k, c)

    def field_and_gradient(self, points: ArrayLike) -> tuple[Array, Array]:
        """``field`` and ``gradient`` at the same points from one kernel evaluation (the
        same numbers as the two calls)."""
        P = np.atleast_2d(np.asarray(points, float))
        key = P.tobytes() if P.shape == (1, 3) else None
        hit = None if key is None else self._memo.get(key)
        if hit is None:
            d, k, c = self._kernel(P)
            hit = (np.asarray(c * (k @ self.index)), self._gradient(d, k, c))
            if key is not None:
                remember(self._memo, key, hit, FIELD_MEMO_SIZE)
        return hit[0].copy(), hit[1].copy()

    def _gradient(self, d: Array, k: Array, c: float) -> Array:
        s2 = (self.smoothing * self.resolution) ** 2
        return np.asarray(-c * np.einsum("nk,nkj->nj", k * self.index, d) / s2)

    def seed(self, point: ArrayLike, search: int = 2) -> Array | None:
        """Best configuration of the point's bin, else of the nearest reachable bin within
        ``search`` bins, else None."""
        i = self.row(point)
        if i is not None:
            return self.configs[i].copy()
        tree = self._tree
        if tree is None:
            tree = cKDTree(self.bins)
            object.__setattr__(self, "_tree", tree)
        b = np.floor(np.asarray(point, float) / self.resolution)
        d, j = tree.query(b, distance_upper_bound=search * np.sqrt(3) + 1e-9)
        return None if not np.isfinite(d) else self.configs[int(j)].copy()

    def lookup(
        self, finger: Finger, point: ArrayLike, tol: float = 1e-7, max_iterations: int = 100
    ) -> LookupResult:
        """Best configuration for a palm-frame point [m], refined by damped least-squares
        steps (``reach_points``) until the tip centre is within ``tol`` [m] of it; reached
        when within 10 ``tol``."""
        x = np.asarray(point, float)
        q0 = self.seed(x)
        if q0 is None:
            q0 = finger.nominal.copy()
        q = reach_points(finger, finger.clip(q0)[None], x[None], max_iterations, tol=tol)[0]
        err = float(np.linalg.norm(finger.fingertip(q) - x))
        return LookupResult(
            q=q, reached=err <= tol * 10, error=err, index=finger.conditioning(q).index
        )


def _key(b: NDArray[np.integer]) -> tuple[int, int, int]:
    return int(b[0]), int(b[1]), int(b[2])

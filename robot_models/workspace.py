"""The inverse-kinematic workspace model of a finger (paper 2.2.2).

The finger's workspace (palm frame) is cut into cubic bins, 0.25 in (6.35 mm) by default.
For every reachable bin the model records the joint configuration that maximizes the
weighted manipulability index W(theta) prod sigma_i among those whose fingertip lies in the
bin, and that maximum. It is built by a vectorized quasi-random (Sobol) sampling of joint
space, then a batched refinement of each bin's best sample that keeps its fingertip inside
the bin: a random search, then an ascent along the finger's self-motion from the bin corner
the index's gradient points to (the maximum over a bin usually lies on its boundary). The
result is cached on disk, keyed by the URDF's content, the finger and the build parameters.
benchmarks/workspace_density.py measures how close the per-bin maxima come to a local
optimization in the bin (docs/workspace.md).

On top of the bins the model gives

* a smooth scalar field, the binned index convolved with a Gaussian of width ``smoothing``
  bins, f(x) = h^3 / ((2 pi)^1.5 s^3) sum_b m_b exp(-|x - c_b|^2 / 2 s^2), and its analytic
  gradient (the Hand Prerogative follows it); f falls to 0 outside the workspace;
* a lookup from a palm-frame point to the best configuration of its bin, refined by damped
  Newton steps until the fingertip centre hits the point (or reported unreachable).
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree
from scipy.stats import qmc

from robot_models.arrays import Array
from robot_models.hand import Finger, Hand

log = logging.getLogger(__name__)

BIN_SIZE = 0.00635  # [m] the paper's 0.25 in
FORMAT_VERSION = 1
Progress = Callable[[float, str], None]


@dataclass(frozen=True)
class BuildParameters:
    """How a workspace model is built; every field enters the cache key."""

    resolution: float = BIN_SIZE  # [m] bin edge
    samples: int = 2**18  # joint-space samples (rounded up to a power of 2)
    refine_iterations: int = 30  # random-search iterations per bin (0: none)
    refine_proposals: int = 8  # perturbations per bin and iteration
    polish_iterations: int = 20  # null-space ascent iterations per bin (0: none)
    seed: int = 0
    smoothing: float = 1.0  # Gaussian width of the field, in bins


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
    resolution: float
    bins: NDArray[np.int64]  # (K, 3) bin coordinates: bin = floor(p / resolution)
    configs: Array  # (K, n)
    index: Array  # (K,)
    smoothing: float
    build_time_s: float = 0.0
    samples: int = 0
    _lut: dict[tuple[int, int, int], int] = field(default_factory=dict, repr=False, compare=False)
    _tree: cKDTree | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self._lut:
            self._lut.update({_key(b): i for i, b in enumerate(self.bins)})

    @property
    def centres(self) -> Array:
        """(K, 3) palm-frame centres of the reachable bins [m]."""
        return np.asarray((self.bins + 0.5) * self.resolution, dtype=np.float64)

    def bin_of(self, point: ArrayLike) -> tuple[int, int, int]:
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
        """Smoothed index at palm-frame points (N, 3) -> (N,)."""
        P = np.atleast_2d(np.asarray(points, float))
        _, k, c = self._kernel(P)
        return np.asarray(c * (k @ self.index))

    def gradient(self, points: ArrayLike) -> Array:
        """Analytic gradient (N, 3) of ``field`` [index / m]."""
        P = np.atleast_2d(np.asarray(points, float))
        d, k, c = self._kernel(P)
        s2 = (self.smoothing * self.resolution) ** 2
        return np.asarray(-c * np.einsum("nk,nkj->nj", k * self.index, d) / s2)

    def seed(self, point: ArrayLike, search: int = 2) -> Array | None:
        """Best configuration of the point's bin, else of the nearest reachable bin within
        ``search`` bins, else None."""
        i = self.row(point)
        if i is not None:
            return self.configs[i].copy()
        if self._tree is None:
            object.__setattr__(self, "_tree", cKDTree(self.bins))
        assert self._tree is not None
        b = np.floor(np.asarray(point, float) / self.resolution)
        d, j = self._tree.query(b, distance_upper_bound=search * np.sqrt(3) + 1e-9)
        return None if not np.isfinite(d) else self.configs[int(j)].copy()

    def lookup(
        self, finger: Finger, point: ArrayLike, tol: float = 1e-7, max_iterations: int = 100
    ) -> LookupResult:
        """Best configuration for a palm-frame point, refined to put the tip centre on it."""
        x = np.asarray(point, float)
        q0 = self.seed(x)
        if q0 is None:
            q0 = finger.nominal.copy()
        q = refine_to_point(finger, q0, x, tol=tol, max_iterations=max_iterations)
        err = float(np.linalg.norm(finger.fingertip(q) - x))
        return LookupResult(
            q=q, reached=err <= tol * 10, error=err, index=finger.conditioning(q).index
        )

    # --- persistence ----------------------------------------------------------------------
    def save(self, path: Path) -> None:
        """Write atomically (a temporary file renamed into place)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(
                    fh,
                    finger=self.finger,
                    resolution=self.resolution,
                    bins=self.bins,
                    configs=self.configs,
                    index=self.index,
                    smoothing=self.smoothing,
                    build_time_s=self.build_time_s,
                    samples=self.samples,
                    version=FORMAT_VERSION,
                )
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    @classmethod
    def load(cls, path: Path) -> WorkspaceModel | None:
        """The model stored at ``path``, or None when absent, unreadable or of another format."""
        try:
            with np.load(path, allow_pickle=False) as z:
                if int(z["version"]) != FORMAT_VERSION:
                    return None
                return cls(
                    finger=str(z["finger"]),
                    resolution=float(z["resolution"]),
                    bins=z["bins"].astype(np.int64),
                    configs=z["configs"],
                    index=z["index"],
                    smoothing=float(z["smoothing"]),
                    build_time_s=float(z["build_time_s"]),
                    samples=int(z["samples"]),
                )
        except (OSError, KeyError, ValueError):
            return None


def _key(b: NDArray[np.integer]) -> tuple[int, int, int]:
    return int(b[0]), int(b[1]), int(b[2])


def refine_to_point(
    finger: Finger,
    q0: Array,
    x: Array,
    tol: float = 1e-7,
    max_iterations: int = 100,
    damping: float = 1e-4,
) -> Array:
    """Damped Newton steps, clipped to the joint limits, putting the tip centre on x."""
    q = finger.clip(q0)
    lam = damping
    err = float(np.linalg.norm(finger.fingertip(q) - x))
    for _ in range(max_iterations):
        if err <= tol:
            break
        p, J = finger.fingertip(q), finger.jacobian(q)
        e = x - p
        dq = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(3), e)
        q_new = finger.clip(q + dq)
        new_err = float(np.linalg.norm(finger.fingertip(q_new) - x))
        if new_err < err:
            q, err, lam = q_new, new_err, max(lam / 10, 1e-12)
        else:
            lam *= 10
            if lam > 1e3:
                break
    return q


def cache_key(hand: Hand, finger: Finger, params: BuildParameters) -> str:
    """Content key of a finger's model: URDF text, frames, limits, nominal, parameters."""
    h = hashlib.sha256()
    h.update(hand.digest.encode())
    h.update(f"{finger.name}|{finger.spec.tip_frame}|{hand.spec.palm_frame}|".encode())
    h.update(np.concatenate([finger.lower, finger.upper, finger.nominal]).tobytes())
    h.update(repr((params, FORMAT_VERSION)).encode())
    return h.hexdigest()[:32]


def _samples(finger: Finger, n: int, seed: int) -> Array:
    m = int(np.ceil(np.log2(max(n, 2))))
    U = qmc.Sobol(d=finger.dof, scramble=True, seed=seed).random_base2(m)
    return np.asarray(finger.lower + U * (finger.upper - finger.lower))


def _best_per_bin(keys: NDArray[np.int64], index: Array) -> tuple[NDArray[np.int64], NDArray]:
    """Unique bin keys (K, 3) and, for each, the position of its highest index."""
    order = np.lexsort((-index, keys[:, 2], keys[:, 1], keys[:, 0]))
    k = keys[order]
    first = np.ones(len(k), dtype=bool)
    first[1:] = np.any(k[1:] != k[:-1], axis=1)
    return k[first], order[first]


def _refine(
    finger: Finger,
    Q: Array,
    bins: NDArray[np.int64],
    h: float,
    iterations: int,
    proposals: int,
    seed: int,
) -> tuple[Array, Array]:
    """Batched (1 + lambda) evolution strategy per bin: perturb each bin's configuration
    ``proposals`` times, keep the best that raises the index with the tip still in the bin,
    and adapt the step (grow on success, shrink on failure).

    Gradient ascent does worse here: the best configurations sit near singular, extended
    fingers at the workspace's edge, where the correction back into the bin overshoots.
    """
    rng = np.random.default_rng(seed)
    K, n = Q.shape
    lo = np.repeat(bins * h, proposals, axis=0)
    hi = np.repeat((bins + 1) * h, proposals, axis=0)
    _, f = finger.batch_index(Q)
    step = np.full(K, 0.05)  # [rad]
    rows = np.arange(K)
    for _ in range(iterations):
        C = Q[:, None, :] + step[:, None, None] * rng.normal(size=(K, proposals, n))
        C = np.clip(C, finger.lower, finger.upper).reshape(-1, n)
        pc, fc = finger.batch_index(C)
        inside = np.all((pc >= lo) & (pc < hi), axis=1)
        fc = np.where(inside, fc, -np.inf).reshape(K, proposals)
        j = np.argmax(fc, axis=1)
        best = fc[rows, j]
        ok = best > f
        Q = np.where(ok[:, None], C.reshape(K, proposals, n)[rows, j], Q)
        f = np.where(ok, best, f)
        step = np.clip(np.where(ok, step * 1.3, step * 0.7), 1e-4, 0.3)
    return Q, f


def _reach(finger: Finger, Q: Array, X: Array, iterations: int) -> Array:
    """Batched damped Newton steps moving each tip toward its target X (joint-clipped)."""
    eye = 1e-10 * np.eye(3)
    for _ in range(iterations):
        p, J = finger.batch(Q)
        y = np.linalg.solve(J @ np.transpose(J, (0, 2, 1)) + eye, (X - p)[..., None])[..., 0]
        Q = np.clip(Q + np.einsum("nji,nj->ni", J, y), finger.lower, finger.upper)
    return Q


def _polish(
    finger: Finger, Q: Array, f: Array, bins: NDArray[np.int64], h: float, iterations: int
) -> tuple[Array, Array]:
    """Second refinement stage: the per-bin maximum usually lies on the bin's boundary.

    Two candidates per bin: hold the tip where it is, or move it to the bin corner that the
    index's task-space gradient points to; then ascend the index along the self-motion
    (the Jacobian's null space) with the tip held, by directional finite differences.
    """
    K, n = Q.shape
    lo, hi = bins * h, (bins + 1) * h
    p, J = finger.batch(Q)
    Jp = np.einsum(
        "nji,njk->nik", J, np.linalg.inv(J @ np.transpose(J, (0, 2, 1)) + 1e-12 * np.eye(3))
    )  # (K, n, 3) pseudo-inverse
    eps = 1e-6

    def slope(Qx: Array, D: Array) -> Array:
        _, fp = finger.batch_index(np.clip(Qx + eps * D, finger.lower, finger.upper))
        _, fm = finger.batch_index(np.clip(Qx - eps * D, finger.lower, finger.upper))
        return np.asarray(fp - fm)

    gx = np.stack([slope(Q, Jp[:, :, k]) for k in range(3)], axis=1)
    margin = 1e-4 * h
    X = np.concatenate([p, np.where(gx > 0, hi - margin, lo + margin)])
    lo2, hi2 = np.concatenate([lo, lo]), np.concatenate([hi, hi])
    Qs = _reach(finger, np.concatenate([Q, Q]), X, 5)
    ps, fs = finger.batch_index(Qs)
    fs = np.where(np.all((ps >= lo2) & (ps < hi2), axis=1), fs, -np.inf)
    step = np.full(len(Qs), 0.05)  # [rad]
    for _ in range(iterations):
        _, Js = finger.batch(Qs)
        N = np.linalg.svd(Js)[2][:, 3:, :]  # (2K, n - 3, n) null-space basis
        g = np.stack([slope(Qs, N[:, k]) for k in range(N.shape[1])], axis=1)
        d = np.einsum("mk,mkn->mn", g, N)
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        C = _reach(finger, np.clip(Qs + step[:, None] * d, finger.lower, finger.upper), X, 2)
        pc, fc = finger.batch_index(C)
        ok = np.all((pc >= lo2) & (pc < hi2), axis=1) & (fc > fs)
        Qs = np.where(ok[:, None], C, Qs)
        fs = np.where(ok, fc, fs)
        step = np.clip(np.where(ok, step * 1.5, step * 0.5), 1e-5, 0.3)
    fs2, Qs2 = fs.reshape(2, K), Qs.reshape(2, K, n)
    j = np.argmax(fs2, axis=0)
    fb, Qb = fs2[j, np.arange(K)], Qs2[j, np.arange(K)]
    better = fb > f
    return np.where(better[:, None], Qb, Q), np.where(better, fb, f)


def build_workspace(
    hand: Hand, finger: str, params: BuildParameters | None = None, progress: Progress | None = None
) -> WorkspaceModel:
    """Sample, bin and refine one finger's workspace (no cache)."""
    params = params or BuildParameters()
    f = hand.finger(finger)
    t0 = time.perf_counter()
    say = progress or (
        lambda frac, msg: log.info("%s %s: %3.0f%% %s", hand.name, finger, 100 * frac, msg)
    )
    say(0.0, f"sampling {params.samples} configurations")
    Q = _samples(f, params.samples, params.seed)
    chunk = 1 << 15
    P = np.empty((len(Q), 3))
    F = np.empty(len(Q))
    for i in range(0, len(Q), chunk):
        P[i : i + chunk], F[i : i + chunk] = f.batch_index(Q[i : i + chunk])
        say(0.6 * min(1.0, (i + chunk) / len(Q)), "sampling")
    keys = np.floor(P / params.resolution).astype(np.int64)
    bins, rows = _best_per_bin(keys, F)
    say(0.6, f"{len(bins)} reachable bins; refining")
    Qb, Fb = Q[rows], F[rows]
    if params.refine_iterations > 0:
        Qb, Fb = _refine(
            f,
            Qb,
            bins,
            params.resolution,
            params.refine_iterations,
            params.refine_proposals,
            params.seed,
        )
    if params.polish_iterations > 0:
        say(0.8, "polishing on the bin boundaries")
        Qb, Fb = _polish(f, Qb, Fb, bins, params.resolution, params.polish_iterations)
    model = WorkspaceModel(
        finger=finger,
        resolution=params.resolution,
        bins=bins,
        configs=Qb,
        index=Fb,
        smoothing=params.smoothing,
        build_time_s=time.perf_counter() - t0,
        samples=len(Q),
    )
    say(1.0, f"built in {model.build_time_s:.2f} s")
    return model


def load_or_build(
    hand: Hand,
    finger: str,
    cache_dir: str | Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> WorkspaceModel:
    """The cached model when the cache holds one for exactly this input, else a new build
    (then written to the cache). ``cache_dir=None`` disables the cache."""
    params = params or BuildParameters()
    if cache_dir is None:
        return build_workspace(hand, finger, params, progress)
    key = cache_key(hand, hand.finger(finger), params)
    path = Path(cache_dir) / f"workspace-{hand.name}-{finger}-{key}.npz"
    model = WorkspaceModel.load(path)
    if model is not None:
        return model
    model = build_workspace(hand, finger, params, progress)
    model.save(path)
    return model


def hand_workspaces(
    hand: Hand,
    cache_dir: str | Path | None,
    params: BuildParameters | None = None,
    progress: Progress | None = None,
) -> dict[str, WorkspaceModel]:
    """The workspace model of every finger of the hand."""
    return {
        name: load_or_build(hand, name, cache_dir, params, progress) for name in hand.finger_names
    }

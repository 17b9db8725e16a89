"""Building a finger's workspace model: quasi-random (Sobol) sampling of joint space, the
best sample per bin, a batched random-search refinement that keeps each tip in its bin, and
a polish along the finger's self-motion from the bin corner the index's gradient points to
(the maximum over a bin usually lies on its boundary).

benchmarks/workspace_density.py measures how close the per-bin maxima come to a local
optimization in the bin (docs/workspace.md).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robot_models.arrays import Array, IntArray
from robot_models.fingertip_ik import reach_points
from robot_models.hand import Finger, Hand
from robot_models.workspace.model import WorkspaceModel

log = logging.getLogger(__name__)

BIN_SIZE = 0.00635  # [m] the paper's 0.25 in
Progress = Callable[[float, str], None]  # (fraction done in [0, 1], message)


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


def _samples(finger: Finger, n: int, seed: int) -> Array:
    from scipy.stats import qmc  # imported here: scipy.stats costs ~0.4 s at start-up

    m = int(np.ceil(np.log2(max(n, 2))))
    U = qmc.Sobol(d=finger.dof, scramble=True, seed=seed).random_base2(m)
    return np.asarray(finger.lower + U * (finger.upper - finger.lower))


def _best_per_bin(keys: IntArray, index: Array) -> tuple[IntArray, IntArray]:
    """Unique bin keys (K, 3) and, for each, the position of its highest index."""
    order = np.lexsort((-index, keys[:, 2], keys[:, 1], keys[:, 0]))
    k = keys[order]
    first = np.ones(len(k), dtype=bool)
    first[1:] = np.any(k[1:] != k[:-1], axis=1)
    return k[first], order[first]


def _refine(
    finger: Finger,
    Q: Array,
    bins: IntArray,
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


def _polish(
    finger: Finger, Q: Array, f: Array, bins: IntArray, h: float, iterations: int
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
    Qs = reach_points(finger, np.concatenate([Q, Q]), X, 5)
    ps, fs = finger.batch_index(Qs)
    fs = np.where(np.all((ps >= lo2) & (ps < hi2), axis=1), fs, -np.inf)
    step = np.full(len(Qs), 0.05)  # [rad]
    # A finger of three joints or fewer has no self-motion: the tip fixes its joints, so
    # only the two candidates above compete.
    for _ in range(iterations if n > 3 else 0):
        _, Js = finger.batch(Qs)
        N = np.linalg.svd(Js)[2][:, 3:, :]  # (2K, n - 3, n) null-space basis
        g = np.stack([slope(Qs, N[:, k]) for k in range(N.shape[1])], axis=1)
        d = np.einsum("mk,mkn->mn", g, N)
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        C = reach_points(finger, np.clip(Qs + step[:, None] * d, finger.lower, finger.upper), X, 2)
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

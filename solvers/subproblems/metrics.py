"""Grasp quality metrics of any contact set, computed for results (not in the loop).

* ``epsilon``: the Ferrari-Canny L1 metric, the radius of the largest origin-centred ball
  inside the convex hull of every contact's friction-pyramid edge wrenches (unit normal
  force each, ``edges`` per cone); 0 unless the hull holds the origin in its interior.
  Computed with Qhull (scipy.spatial.ConvexHull): a few ms, so for results, not loops.
* ``min_singular_value`` of G = [G_1 ... G_n] (6 x 3n) and ``isotropy`` sigma_min/sigma_max.
* ``force_closure``: rank 6 and a strictly interior internal force (exact cones).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from robot_models.arrays import Array
from solvers.programs.status import SolverOptions
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.grasp_forces import CLOSURE_TOLERANCE, force_closure_margin
from solvers.subproblems.rank import wrench_rank


@dataclass(frozen=True)
class GraspMetrics:
    epsilon: float
    min_singular_value: float
    isotropy: float
    wrench_rank: int
    force_closure: bool
    closure_margin: float


def edge_wrenches(system: ContactSystem, edges: int = 8) -> Array:
    """(6, n * edges): the pyramid edges' wrenches, unit normal force each."""
    phi = 2 * np.pi * np.arange(edges) / edges
    out = []
    for G, mu in zip(system.G, system.friction, strict=True):
        E = np.vstack([np.ones(edges), mu * np.cos(phi), mu * np.sin(phi)])
        out.append(G @ E)
    return np.concatenate(out, axis=1)


def epsilon_l1(system: ContactSystem, edges: int = 8) -> float:
    """Ferrari-Canny epsilon (L1): 0 unless the edge wrenches' hull holds the origin."""
    if wrench_rank(system) < 6 or np.all(system.friction == 0):
        return 0.0
    W = edge_wrenches(system, edges).T
    try:
        hull = ConvexHull(W)
    except (QhullError, ValueError):
        return 0.0
    offsets = hull.equations[:, -1]  # normal . x + offset <= 0 inside, unit normals
    if np.any(offsets >= 0):
        return 0.0
    return float(np.min(-offsets))


def grasp_matrix_singular_values(system: ContactSystem) -> Array:
    G = np.concatenate(list(system.G), axis=1)
    s = np.zeros(6)
    sv = np.linalg.svd(G, compute_uv=False)
    s[: len(sv)] = sv
    return s


def grasp_metrics(
    system: ContactSystem, edges: int = 8, options: SolverOptions | None = None
) -> GraspMetrics:
    s = grasp_matrix_singular_values(system)
    rank = wrench_rank(system)
    margin = force_closure_margin(system, options) if rank == 6 else 0.0
    return GraspMetrics(
        epsilon=epsilon_l1(system, edges),
        min_singular_value=float(s[-1]),
        isotropy=float(s[-1] / s[0]) if s[0] > 0 else 0.0,
        wrench_rank=rank,
        force_closure=bool(rank == 6 and margin > CLOSURE_TOLERANCE),
        closure_margin=margin,
    )

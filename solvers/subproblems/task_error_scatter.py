"""The task-error SOCP's data written in one scatter (ellipsoid capability sets).

Every task wrench's block of the SOCP holds the same contact data (the -1 on its s_k, the
wrench matrices G_i, the friction cones' -diag(mu_i, 1, 1), the ellipsoids' -A_i): one
vector of those values, tiled K times, is written at positions computed once from the
program's blocks, and the K task wrenches into b at theirs. The constant rows (the
ellipsoids' 1) are written once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_models.arrays import Array
from solvers.programs.conic import ConicProgram
from solvers.subproblems.contact_system import ContactSystem
from solvers.subproblems.force_set import DirectForceSet


@dataclass(frozen=True)
class TaskErrorScatter:
    a_positions: NDArray[np.int64]  # into A's value vector, in ``a_values``' order
    b_positions: NDArray[np.int64]  # the K task wrenches' rows of b, k after k

    @classmethod
    def of(
        cls,
        p: ConicProgram,
        s_blocks: Sequence[int],
        g_blocks: Sequence[Sequence[int]],
        force_sets: Sequence[DirectForceSet],
        rows: Sequence[int],
    ) -> TaskErrorScatter:
        blocks: list[int] = []
        for s, gs, fs in zip(s_blocks, g_blocks, force_sets, strict=True):
            blocks += [s, *gs]
            for fric, (cap, r) in zip(fs._fric, fs._cap, strict=True):
                blocks += [fric, cap]
                p.b[r] = 1.0  # the ellipsoid's (1, A f) in SOC(4)
        b = np.concatenate([np.arange(r + 1, r + 7) for r in rows])
        return cls(p.A.positions(blocks), b)

    @staticmethod
    def a_values(system: ContactSystem, K: int) -> Array:
        """The values of one task wrench's blocks, tiled for all K."""
        n = system.n
        fric = np.zeros((n, 3, 3))
        fric[:, 0, 0] = -system.friction
        fric[:, 1, 1] = fric[:, 2, 2] = -1.0
        contact = np.concatenate([fric.reshape(n, 9), -system.A.reshape(n, 9)], axis=1)
        one = np.concatenate([[-1.0], system.G.reshape(-1), contact.ravel()])
        return np.tile(one, K)

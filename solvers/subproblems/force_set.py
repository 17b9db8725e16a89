"""The feasible contact forces of a ContactSystem, written into a problem twice over:
as rows of a direct ConicProgram, and as cvxpy constraints over Parameters.

One copy of the forces is n contiguous triples (f_n, f_1, f_2) starting at a column; a
subproblem may hold several copies (one per task wrench).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from solvers.programs.conic import ConicProgram
from solvers.subproblems.contact_system import ContactSystem, as_shape_key

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp


class DirectForceSet:
    """Friction cones and capability sets of one force copy, as rows of a ConicProgram.

    With ``margin_col`` every cone is shrunk by that variable m: (mu f_n - m, f_t) in SOC and
    f_n >= m (interior forces, for force closure and the friction margin).
    """

    def __init__(
        self,
        prog: ConicProgram,
        col: int,
        shape_key: tuple[object, ...],
        margin_col: int | None = None,
        capability: bool = True,
    ) -> None:
        n, kind, rows = as_shape_key(shape_key)
        self.capability = capability
        self.prog, self.n, self.kind = prog, n, kind
        self._fric: list[int] = []  # -diag(mu, 1, 1) on f_i
        self._cap: list[tuple[int, int]] = []  # (block, first row)
        self._plus_one: list[int] = []  # blocks holding +1 (margin terms)
        self._minus_one: list[int] = []  # blocks holding -1 (f_n in f_n - m >= 0)
        self._rows = tuple(int(r) for r in rows) if kind == "torque" else (0,) * n
        for i in range(n):
            c = col + 3 * i
            r = prog.rows("soc", 3)
            self._fric.append(prog.a_block(r, c, (3, 3)))
            if margin_col is not None:
                self._plus_one.append(prog.a_block(r, margin_col, (1, 1)))
                rn = prog.rows("nonneg", 1)
                self._minus_one.append(prog.a_block(rn, c, (1, 1)))
                self._plus_one.append(prog.a_block(rn, margin_col, (1, 1)))
            if not capability:
                continue
            if kind == "ellipsoid":  # (1, A f) in SOC(4)
                r = prog.rows("soc", 4)
                self._cap.append((prog.a_block(r + 1, c, (3, 3)), r))
            else:  # b -+ B f >= 0
                k = int(rows[i])
                r = prog.rows("nonneg", 2 * k)
                self._cap.append((prog.a_block(r, c, (2 * k, 3)), r))

    def set(self, system: ContactSystem) -> None:
        p = self.prog
        for i in range(self.n):
            p.set_a(self._fric[i], -np.diag([system.friction[i], 1.0, 1.0]))
            if not self.capability:
                continue
            block, r = self._cap[i]
            if self.kind == "ellipsoid":
                p.b[r] = 1.0
                p.set_a(block, -system.A[i])
            else:
                B, b = system.B[i], system.b[i]
                p.set_a(block, np.vstack([B, -B]))
                p.b[r : r + 2 * len(b)] = np.concatenate([b, b])
        for block in self._plus_one:
            p.set_a(block, [[1.0]])
        for block in self._minus_one:
            p.set_a(block, [[-1.0]])

    def capability_duals(self, z: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per contact, the duals of its capability rows in the solution's ``z``:
        (z_0, z_1..3) of the ellipsoid's SOC(4), or the 2 r_i duals of b -+ B f >= 0."""
        out = []
        for (_, r), rows in zip(self._cap, self._rows, strict=True):
            out.append(z[r : r + (4 if self.kind == "ellipsoid" else 2 * rows)].copy())
        return tuple(out)


class CvxpyForceSet:
    """The same sets over cvxpy Parameters (DPP), for one or more force copies."""

    def __init__(self, shape_key: tuple[object, ...]) -> None:
        n, kind, rows = as_shape_key(shape_key)
        self.n, self.kind = n, kind
        self.G = [cp.Parameter((6, 3), name=f"G{i}") for i in range(n)]
        self.mu = cp.Parameter(n, nonneg=True, name="mu")
        if kind == "ellipsoid":
            self.A = [cp.Parameter((3, 3), name=f"A{i}") for i in range(n)]
        else:
            self.B = [cp.Parameter((int(rows[i]), 3), name=f"B{i}") for i in range(n)]
            self.b = [cp.Parameter(int(rows[i]), nonneg=True, name=f"b{i}") for i in range(n)]

    def assign(self, system: ContactSystem) -> None:
        for i in range(self.n):
            self.G[i].value = system.G[i]
        self.mu.value = system.friction
        for i in range(self.n):
            if self.kind == "ellipsoid":
                self.A[i].value = system.A[i]
            else:
                self.B[i].value = system.B[i]
                self.b[i].value = system.b[i]

    def constraints(
        self, f: list[cp.Variable], margin: cp.Variable | None = None, capability: bool = True
    ) -> list:
        out = []
        for i in range(self.n):
            fi = f[i]
            m = 0 if margin is None else margin
            out.append(cp.SOC(self.mu[i] * fi[0] - m, fi[1:]))
            if margin is not None:
                out.append(fi[0] >= margin)
            if not capability:
                continue
            if self.kind == "ellipsoid":
                out.append(cp.norm(self.A[i] @ fi, 2) <= 1)
            else:
                out.append(cp.abs(self.B[i] @ fi) <= self.b[i])
        return out

    def wrench(self, f: list[cp.Variable]) -> cp.Expression:
        return sum((self.G[i] @ f[i] for i in range(self.n)), start=cp.Constant(np.zeros(6)))

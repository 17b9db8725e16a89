"""Contact-system capability along a wrench direction (subproblem 1, SOCP).

    maximize t  s.t.  sum_i G_i f_i = t d,  f_i in its friction cone and capability set,

with d a unit wrench. Along the orthonormal basis b_j of the contacts' wrench space (both
senses) this is the paper's "contact system capability along b_i".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from solvers.errors import SubproblemError
from solvers.programs.conic import ConicProgram
from solvers.programs.cvx import solve_cvxpy
from solvers.programs.status import SolveInfo, SolverOptions
from solvers.programs.status import worst_status as worst_status  # re-export: its old home
from solvers.subproblems.contact_system import ContactSystem, as_shape_key
from solvers.subproblems.force_set import CvxpyForceSet, DirectForceSet
from solvers.subproblems.rank import wrench_space_basis
from solvers.subproblems.subproblem import Subproblem

if TYPE_CHECKING:
    import cvxpy as cp
else:  # imported on first use (solvers/programs/lazy.py)
    from solvers.programs.lazy import cvxpy as cp


@dataclass(frozen=True)
class CapabilityData:
    """The checked inputs of one capability solve."""

    system: ContactSystem
    direction: Array  # (6,) the unit wrench d


@dataclass(frozen=True)
class CapabilityResult:
    value: float  # t*: the largest multiple of the unit direction the contacts can produce
    forces: Array  # (n, 3) contact-coordinate forces achieving it
    info: SolveInfo
    data: CapabilityData


@dataclass(frozen=True)
class BasisCapability:
    """Capability along +b_j and -b_j of the wrench space's orthonormal basis (6, r)."""

    basis: Array
    plus: Array  # (r,)
    minus: Array  # (r,)
    infos: tuple[SolveInfo, ...]
    plus_forces: Array  # (r, n, 3) forces producing plus_j b_j (0 where unusable)
    minus_forces: Array  # (r, n, 3) forces producing -minus_j b_j


@dataclass(frozen=True)
class CapabilityProgram:
    """The direct SOCP over x = (t, f_1, ..., f_n): the block of -d and of each G_i."""

    program: ConicProgram
    t_block: int
    g_blocks: tuple[int, ...]
    forces: DirectForceSet


@dataclass(frozen=True)
class CapabilityForm:
    """The cvxpy form: maximize t s.t. sum_i G_i f_i = t d, f in the force set."""

    problem: cp.Problem
    forces: CvxpyForceSet
    d: cp.Parameter
    f: list[cp.Variable]
    t: cp.Variable


class WrenchCapability(
    Subproblem[CapabilityData, CapabilityResult, CapabilityProgram, CapabilityForm]
):
    """Built once per contact-system shape; ``solve(system, direction)`` re-solves."""

    conic = True

    def __init__(self, shape_key: tuple[object, ...], options: SolverOptions | None = None):
        self.shape_key = as_shape_key(shape_key)
        self.n = self.shape_key.n
        super().__init__(options or SolverOptions())

    def validate(self, system: ContactSystem, direction: ArrayLike) -> CapabilityData:
        if system.shape_key != self.shape_key:
            raise SubproblemError(f"system shape {system.shape_key} != {self.shape_key}")
        d = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(d))
        if d.shape != (6,) or not np.isfinite(norm) or norm == 0:
            raise SubproblemError("a direction must be a non-zero finite 6-vector")
        return CapabilityData(system, d / norm)

    # --- direct path --------------------------------------------------------------------
    def build_direct(self) -> CapabilityProgram:
        n = self.n
        p = ConicProgram(1 + 3 * n)
        r = p.rows("zero", 6)
        t_block = p.a_block(r, 0, (6, 1))
        g_blocks = tuple(p.a_block(r, 1 + 3 * i, (6, 3)) for i in range(n))
        forces = DirectForceSet(p, 1, self.shape_key)
        p.finalize()
        p.q[0] = -1.0
        return CapabilityProgram(p, t_block, g_blocks, forces)

    def solve_direct(self, data: CapabilityData) -> CapabilityResult:
        prog = self.program
        p, system = prog.program, data.system
        p.set_a(prog.t_block, -data.direction[:, None])
        for i in range(self.n):
            p.set_a(prog.g_blocks[i], system.G[i])
        prog.forces.set(system)
        sol = p.solve(self.options)
        return CapabilityResult(float(sol.x[0]), sol.x[1:].reshape(self.n, 3), sol.info, data)

    # --- cvxpy path ---------------------------------------------------------------------
    def formulate(self) -> CapabilityForm:
        fs = CvxpyForceSet(self.shape_key)
        d = cp.Parameter(6, name="d")
        f = [cp.Variable(3, name=f"f{i}") for i in range(self.n)]
        t = cp.Variable(name="t")
        cons = [fs.wrench(f) == t * d, *fs.constraints(f)]
        return CapabilityForm(cp.Problem(cp.Maximize(t), cons), fs, d, f, t)

    def build_cvxpy(self) -> cp.Problem:
        return self.cvxpy_form.problem

    def assign(self, form: CapabilityForm, data: CapabilityData) -> cp.Problem:
        form.forces.assign(data.system)
        form.d.value = data.direction
        return form.problem

    def solve_cvxpy(self, data: CapabilityData) -> CapabilityResult:
        form = self.cvxpy_form
        info = solve_cvxpy(self.assign(form, data), self.options)
        if not info.status.usable or form.t.value is None:
            return CapabilityResult(np.nan, np.full((self.n, 3), np.nan), info, data)
        return CapabilityResult(
            float(form.t.value), np.array([fi.value for fi in form.f]), info, data
        )

    # --- the paper's basis --------------------------------------------------------------
    def along_basis(self, system: ContactSystem) -> BasisCapability:
        """Capabilities along +-b_j of the wrench space's orthonormal basis."""
        basis = wrench_space_basis(system)
        plus: list[float] = []
        minus: list[float] = []
        plus_f: list[Array] = []
        minus_f: list[Array] = []
        infos: list[SolveInfo] = []
        for j in range(basis.shape[1]):
            for sign, out, out_f in ((1.0, plus, plus_f), (-1.0, minus, minus_f)):
                res = self.solve(system, sign * basis[:, j])
                ok = res.info.status.usable and res.value > 0
                out.append(max(res.value, 0.0) if res.info.status.usable else 0.0)
                out_f.append(res.forces if ok else np.zeros((self.n, 3)))
                infos.append(res.info)
        r = basis.shape[1]
        shape = (r, self.n, 3)
        return BasisCapability(
            basis,
            np.array(plus),
            np.array(minus),
            tuple(infos),
            np.array(plus_f).reshape(shape),
            np.array(minus_f).reshape(shape),
        )

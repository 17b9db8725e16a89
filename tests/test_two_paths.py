"""Every SOCP subproblem: the direct Clarabel path and the cvxpy (DPP) path agree."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from solvers.programs.cvx import installed
from solvers.programs.status import SolverOptions, SolveStatus
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError
from tests.contacts import random_system

CVX = SolverOptions(backend="cvxpy")
KINDS = ["ellipsoid", "torque"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", [1, 2, 4])
def test_capability_paths_agree(kind: str, n: int) -> None:
    """Same optimal t (1e-6 relative) and forces producing the same wrench t d."""
    rng = np.random.default_rng(n)
    for _ in range(5):
        s = random_system(rng, n, kind=kind)
        d = rng.normal(size=6)
        a = WrenchCapability(s.shape_key).solve(s, d)
        b = WrenchCapability(s.shape_key, CVX).solve(s, d)
        assert a.info.status == b.info.status == SolveStatus.OPTIMAL
        assert a.value == pytest.approx(b.value, rel=1e-6, abs=1e-8)
        u = d / np.linalg.norm(d)
        np.testing.assert_allclose(s.wrench(a.forces), a.value * u, atol=1e-7)
        np.testing.assert_allclose(s.wrench(b.forces), b.value * u, atol=1e-6)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", [1, 3])
def test_task_error_paths_agree(kind: str, n: int) -> None:
    """Same error (1e-6 relative) and residuals. The best producible wrench is unique, but
    where the optimum is flat an interior-point solution is only accurate to about
    sqrt(tolerance) in the solution while the value is accurate to the tolerance."""
    rng = np.random.default_rng(10 + n)
    for _ in range(4):
        s = random_system(rng, n, kind=kind)
        T = task_set(rng.uniform(0, 1.5, 6), anticipated=rng.normal(size=6) * 0.3)
        a = TaskError(s.shape_key, T.size).solve(s, T)
        b = TaskError(s.shape_key, T.size, CVX).solve(s, T)
        assert a.info.status.usable and b.info.status.usable
        assert a.error == pytest.approx(b.error, rel=1e-6, abs=1e-8)
        np.testing.assert_allclose(a.residuals, b.residuals, atol=2e-4)


@pytest.mark.parametrize("kind", KINDS)
def test_paper_error_model_paths_agree(kind: str) -> None:
    rng = np.random.default_rng(3)
    s = random_system(rng, 2, kind=kind)
    T = task_set([1.0] * 6)
    a = TaskError(s.shape_key, T.size, model="paper").solve(s, T)
    b = TaskError(s.shape_key, T.size, CVX, model="paper").solve(s, T)
    assert a.error == pytest.approx(b.error, rel=1e-6)


@pytest.mark.parametrize("objective", ["min_internal", "max_margin"])
def test_grasp_force_paths_agree(objective: str) -> None:
    rng = np.random.default_rng(5)
    done = 0
    while done < 4:
        s = random_system(rng, 4, mu=1.0)
        w = rng.normal(size=6) * 0.05
        a = GraspForceOptimization(s.shape_key, objective).solve(s, w)
        b = GraspForceOptimization(s.shape_key, objective, CVX).solve(s, w)
        assert a.info.status == b.info.status
        if not a.info.status.usable:
            continue
        done += 1
        np.testing.assert_allclose(s.wrench(a.forces), w, atol=1e-7)
        if objective == "min_internal":  # strictly convex: one solution
            np.testing.assert_allclose(a.forces, b.forces, atol=1e-5)
        else:
            assert a.margin == pytest.approx(b.margin, rel=1e-5, abs=1e-8)


def test_cvxpy_problems_are_dpp() -> None:
    rng = np.random.default_rng(0)
    for kind in KINDS:
        s = random_system(rng, 3, kind=kind)
        assert WrenchCapability(s.shape_key, CVX).build_cvxpy().is_dpp()
        assert TaskError(s.shape_key, 12, CVX).build_cvxpy().is_dpp()
        for obj in ("min_internal", "max_margin", "closure"):
            assert GraspForceOptimization(s.shape_key, obj, CVX).build_cvxpy().is_dpp()


SOCP_SOLVERS = [
    s for s in installed() if s in ("clarabel", "scs", "ecos", "ecos_bb", "mosek", "cvxopt")
]


@pytest.mark.parametrize("solver", installed())
def test_every_installed_cvxpy_solver_runs_or_says_why(solver: str) -> None:
    """SOCP-capable solvers agree with Clarabel direct; the others return a status."""
    rng = np.random.default_rng(1)
    s = random_system(rng, 2)
    T = task_set([1.0] * 6)
    ref = TaskError(s.shape_key, T.size).solve(s, T)
    res = TaskError(s.shape_key, T.size, SolverOptions(solver=solver, tolerance=1e-7)).solve(s, T)
    if solver in SOCP_SOLVERS:
        assert res.info.status.usable, res.info
        assert res.error == pytest.approx(ref.error, rel=1e-3, abs=1e-4)
    else:
        assert res.info.status == SolveStatus.ERROR and res.info.message


def test_unknown_solver_is_an_error_status() -> None:
    rng = np.random.default_rng(1)
    s = random_system(rng, 1)
    res = WrenchCapability(s.shape_key, SolverOptions(solver="nope")).solve(s, np.ones(6))
    assert res.info.status == SolveStatus.ERROR and "not installed" in res.info.message


def test_cvxpy_status_names_are_cvxpy_s() -> None:
    """The status map spells cvxpy's names out (so reading it imports nothing): they must be
    cvxpy's own constants."""
    import cvxpy as cp

    from solvers.programs.cvx import _STATUS

    assert set(_STATUS) == {
        cp.OPTIMAL,
        cp.OPTIMAL_INACCURATE,
        cp.INFEASIBLE,
        cp.INFEASIBLE_INACCURATE,
        cp.UNBOUNDED,
        cp.UNBOUNDED_INACCURATE,
        cp.USER_LIMIT,
        cp.SOLVER_ERROR,
    }


def test_the_direct_path_plans_without_importing_cvxpy() -> None:
    """A plan on the direct solver path (the default) never imports cvxpy, nor does importing
    the subproblems; the cvxpy path imports it on first use (its agreement with the direct
    path: the tests above)."""
    script = (
        "import sys\n"
        "import grasp_society as gs\n"
        "plan = gs.plan(gs.example('fig4_two_sites'))\n"
        "import solvers.subproblems.capability, solvers.subproblems.task_error\n"
        "print('cvxpy' in sys.modules, plan.status)\n"
        "from solvers.programs.lazy import cvxpy\n"
        "cvxpy.Variable\n"
        "print('cvxpy' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=300
    ).stdout.split("\n")
    assert out[0].split() == ["False", "best_effort"]
    assert out[1] == "True"

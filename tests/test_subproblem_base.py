"""The Subproblem base: one form built per the options, DPP cvxpy forms, results that keep
their data, failures that can be inspected, and package faces that import."""

from __future__ import annotations

import importlib

import cvxpy as cp
import numpy as np
import pytest

from solvers.errors import SubproblemError
from solvers.programs.status import SolveInfo, SolverOptions, SolveStatus, worst_status
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.contact_system import ShapeKey, as_shape_key, object_only_system
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.hand_step import HandStep
from solvers.subproblems.ik import DifferentialIK
from solvers.subproblems.migration import ObjectMigration
from solvers.subproblems.reach import FingerReach
from solvers.subproblems.subproblem import Subproblem
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError
from tests.contacts import equator, random_system

CVX = SolverOptions(backend="cvxpy")
QP = SolverOptions(solver="osqp")


def _reach(rng: np.random.Generator, k: int, n: int = 4) -> FingerReach:
    return FingerReach(
        J=rng.normal(size=(3, n)) * 0.05,
        q=np.zeros(n),
        lower=-0.02 * np.ones(n),
        upper=0.02 * np.ones(n),
        M=rng.normal(size=(3, k)),
    )


def _all_subproblems(options: SolverOptions | None) -> list[Subproblem]:
    """One of each subproblem (every grasp-force objective) for a torque system."""
    key = random_system(np.random.default_rng(0), 3, kind="torque").shape_key
    qp = options if options is not None else QP
    return [
        WrenchCapability(key, options),
        TaskError(key, 12, options),
        *(GraspForceOptimization(key, o, options) for o in ("min_internal", "max_margin")),
        GraspForceOptimization(key, "closure", options),
        ObjectMigration([0, 4], qp),
        HandStep([4, 3], qp),
        DifferentialIK(4, 3, qp),
    ]


@pytest.mark.parametrize("options", [None, CVX], ids=["direct", "cvxpy"])
def test_the_selected_form_is_built_in_the_constructor_the_other_on_demand(options) -> None:
    """The options' path exists before the first solve; the other is built only on use."""
    for sub in _all_subproblems(options):
        built_direct = sub._program is not None
        assert built_direct == sub.direct
        assert (sub._form is not None) == (not sub.direct)
        assert sub.program is not None and sub.cvxpy_form is not None


def test_every_cvxpy_form_is_dpp() -> None:
    """Each subproblem's named cvxpy form is DPP (re-solves reuse its canonicalization)."""
    for sub in _all_subproblems(CVX):
        form = sub.cvxpy_form
        if isinstance(sub, ObjectMigration):
            form = form.for_tasks(12)
        assert form.problem.is_dpp(), type(sub).__name__


def test_results_keep_their_validated_data() -> None:
    """The result's data is the checked input: a unit direction, the load as an array."""
    s = random_system(np.random.default_rng(2), 2)
    res = WrenchCapability(s.shape_key).solve(s, [2.0, 0, 0, 0, 0, 0])
    assert res.data.system is s
    np.testing.assert_array_equal(res.data.direction, [1.0, 0, 0, 0, 0, 0])
    gf = GraspForceOptimization(s.shape_key).solve(s, (0, 0, 0.1, 0, 0, 0))
    np.testing.assert_array_equal(gf.data.load, [0, 0, 0.1, 0, 0, 0])
    H = np.diag([1.0, 2, 3, 4, 5, 6])
    H[0, 1] = 1.0  # not symmetric: the data keeps the symmetrized H the QP solved
    rng = np.random.default_rng(3)
    hs = HandStep([4]).solve(H, np.ones(6), [_reach(rng, 6)], 0.01, 0.05)
    np.testing.assert_array_equal(hs.data.H, 0.5 * (H + H.T))
    np.testing.assert_array_equal(hs.data.trust, [0.01] * 3 + [0.05] * 3)


def test_an_infeasible_load_is_inspected_through_cvxpy() -> None:
    """A load beyond the contacts' unit normal forces fails; inspecting the result's data
    gives the cvxpy problem of that very solve, which another solver finds infeasible too."""
    s = object_only_system(equator([0, 180], 0.5))
    gf = GraspForceOptimization(s.shape_key, "min_internal")
    res = gf.solve(s, [100.0, 0, 0, 0, 0, 0])  # 100 N along the axis, 1 N per contact
    assert res.info.status == SolveStatus.INFEASIBLE
    problem = gf.inspect(res.data)
    w = next(p for p in problem.parameters() if p.name() == "w")
    np.testing.assert_array_equal(w.value, res.data.load)
    problem.solve(solver="SCS")
    assert problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)


def test_a_time_limited_solve_is_re_run_from_its_data() -> None:
    """Cut short by a tiny time limit, the task error's data re-runs without one (another
    solver, through the inspected problem) to the direct path's optimum."""
    s = random_system(np.random.default_rng(4), 3)
    T = task_set([1.0] * 6)
    te = TaskError(s.shape_key, T.size, SolverOptions(time_limit_s=1e-9))
    res = te.solve(s, T)
    assert res.info.status == SolveStatus.TIME_LIMIT
    problem = te.inspect(res.data)
    problem.solve(solver="CLARABEL")
    assert problem.status == cp.OPTIMAL
    ref = TaskError(s.shape_key, T.size).solve(s, T)
    assert problem.value == pytest.approx(ref.objective, rel=1e-6)


def test_a_qp_step_is_inspected_for_its_task_count() -> None:
    """A migration step's data carries its residual count; inspect picks that form."""
    rng = np.random.default_rng(5)
    mig = ObjectMigration([0, 4])
    e, D = rng.normal(size=(3, 6)) * 0.1, rng.normal(size=(3, 6, 4))
    res = mig.solve(e, D, [None, _reach(rng, 2)], 0.01)
    assert res.info.status.usable and res.data.K == 3
    problem = mig.inspect(res.data)
    problem.solve(solver="CLARABEL")
    delta = next(v for v in problem.variables() if v.name() == "delta")
    np.testing.assert_allclose(delta.value, res.steps.reshape(-1), atol=1e-6)


def test_ik_step_data_inspects_too() -> None:
    """The IK step (no validation: its hot path) keeps its data; inspect re-poses it."""
    ik = DifferentialIK(2, 2)
    J, e, q = np.eye(2), np.array([1.0, -1.0]), np.zeros(2)
    lo, hi = -np.ones(2), np.ones(2)
    sol = ik.step(J, e, q, lo, hi, 0.1, 1e-6)  # the unconstrained step leaves the box
    assert sol.info.solver == "active-set"  # the exact box QP, no solver call
    qp = ik.step(J, e, q, lo, hi, 0.1, 1e-6, closed_form=False)
    assert qp.info.solver == "osqp"
    problem = ik.inspect(sol.data)
    problem.solve(solver="CLARABEL")
    for x in (problem.variables()[0].value, sol.x, qp.x):
        np.testing.assert_allclose(x, [0.1, -0.1], atol=1e-6)


def test_the_paper_model_is_not_one_problem() -> None:
    s = random_system(np.random.default_rng(6), 2)
    T = task_set([1.0] * 6)
    te = TaskError(s.shape_key, T.size, model="paper")
    res = te.solve(s, T)
    with pytest.raises(SubproblemError, match="WrenchCapability"):
        te.inspect(res.data)


def test_shape_keys_are_plain_tuples_checked() -> None:
    """A system's key equals (and hashes as) the plain tuple; a bad key is a typed error."""
    s = random_system(np.random.default_rng(7), 2, kind="torque")
    key = s.shape_key
    assert isinstance(key, ShapeKey) and key == (2, "torque", (4, 4))
    assert hash(key) == hash((2, "torque", (4, 4)))
    assert as_shape_key((2, "torque", (4, 4))) == key
    WrenchCapability((2, "torque", (4, 4))).solve(s, np.ones(6))
    for bad in [(2, "sphere", ()), ("2", "ellipsoid", ()), (2, "ellipsoid"), (2, "torque", [4])]:
        with pytest.raises(SubproblemError):
            as_shape_key(bad)


def test_worst_status_orders_the_outcomes() -> None:
    infos = [SolveInfo(s, "x") for s in (SolveStatus.OPTIMAL, SolveStatus.INFEASIBLE)]
    assert worst_status(infos) == SolveStatus.INFEASIBLE
    assert worst_status([]) == SolveStatus.OPTIMAL
    from solvers.subproblems.capability import worst_status as old_home

    assert old_home is worst_status


@pytest.mark.parametrize("package", ["solvers.programs", "solvers.subproblems"])
def test_every_public_name_imports(package: str) -> None:
    """Each name a package's ``__all__`` states exists there (and nothing is listed twice)."""
    mod = importlib.import_module(package)
    names = mod.__all__
    assert len(set(names)) == len(names)
    for name in names:
        assert hasattr(mod, name), f"{package}.{name}"

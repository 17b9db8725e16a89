"""The planner's fast paths against the slow ones they replace: the IK step's exact box QP
against Clarabel, batched fingertips against Pinocchio, batched signed distances against
the per-point closest-point query."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.registry import load_hand
from robot_models.surfaces import Cylinder
from robot_models.surfaces.box import RoundedBox
from robot_models.surfaces.ellipsoid import Ellipsoid
from robot_models.surfaces.sphere import Sphere
from solvers.programs.qp import QuadraticProgram
from solvers.programs.status import SolverOptions
from solvers.programs.template import SparseTemplate
from solvers.subproblems.box_qp import box_qp, solve_positive_definite
from solvers.subproblems.differential_ik import DifferentialIK
from tests.helpers import touches_first_where_distances_say


def _clarabel_box_qp(H: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    n = len(c)
    qp = QuadraticProgram(n)
    P = qp.p_block(0, 0, (n, n))
    r = qp.rows(n)
    box = qp.a_block(r, 0, (n, n))
    qp.finalize()
    qp.set_a(box, np.eye(n))
    qp.set_p(P, H)
    qp.q[:] = -c
    qp.l[:], qp.u[:] = lo, hi
    return qp.solve(SolverOptions(tolerance=1e-10)).x


@pytest.mark.parametrize("seed", range(40))
def test_box_qp_is_the_qp_optimum(seed: int) -> None:
    """The active-set minimizer meets the KKT conditions and matches Clarabel's optimum."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    A = rng.normal(size=(n + 1, n))
    H = A.T @ A + 0.1 * np.eye(n)
    c = 3 * rng.normal(size=n)
    lo, hi = -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n)
    out = box_qp(H, c, lo, hi)
    assert out is not None
    x, y = out
    assert np.all(x >= lo) and np.all(x <= hi)
    np.testing.assert_allclose(c - H @ x, y, atol=1e-9)  # stationarity with the multipliers
    assert np.all(y[np.isclose(x, lo)] <= 1e-9) and np.all(y[np.isclose(x, hi)] >= -1e-9)
    np.testing.assert_allclose(x, _clarabel_box_qp(H, c, lo, hi), atol=1e-6)
    # Handed the unconstrained minimizer, it skips that first solve and answers the same,
    # bit for bit.
    with_x0 = box_qp(H, c, lo, hi, x0=np.linalg.solve(H, c))
    assert with_x0 is not None
    assert np.array_equal(with_x0[0], x) and np.array_equal(with_x0[1], y)


@pytest.mark.parametrize("seed", range(20))
def test_the_positive_definite_solve_is_numpys_bit_for_bit(seed: int) -> None:
    """``solve_positive_definite`` gives np.linalg.solve's bits on positive definite systems
    of IK sizes (1 to 7, condition numbers up to about 1e8, as the IK's damping allows),
    and np.linalg.solve's own error on a singular one."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    A = rng.normal(size=(3, n)) * 10.0 ** rng.uniform(-3, 1)
    H = A.T @ A + 10.0 ** rng.uniform(-8, 0) * np.eye(n)
    c = rng.normal(size=n)
    assert np.array_equal(solve_positive_definite(H, c), np.linalg.solve(H, c))
    with np.errstate(invalid="ignore"), pytest.raises(np.linalg.LinAlgError):
        solve_positive_definite(np.zeros((n, n)), c)


def test_an_ik_run_is_the_same_through_the_hot_path_as_through_its_steps() -> None:
    """``run`` takes the direct step without its data objects: the same joints, error and
    iterations as the same iteration through ``step`` (the cvxpy-free reference loop)."""
    hand = load_hand("utah_mit")
    f = hand.finger("index")
    ik = DifferentialIK(f.dof, 3)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q0 = f.lower + rng.uniform(0.2, 0.8, f.dof) * (f.upper - f.lower)
        target = f.fingertip(q0 + rng.normal(0, 0.3, f.dof))

        def evaluate(q: np.ndarray, x: np.ndarray = target) -> tuple[np.ndarray, np.ndarray]:
            tip, J = f.tip_and_jacobian(q)
            return x - tip, J

        q, e, it, _ = ik.run(q0, f.lower, f.upper, evaluate, 1e-7, 50, 0.2, 1e-8)
        # the reference: each iteration through the public step
        qr = np.clip(q0, f.lower, f.upper)
        er, J = evaluate(qr)
        steps, stalled = 0, False
        while np.linalg.norm(er) > 1e-7 and steps < 50 and not stalled:
            steps += 1
            dq = ik.step(J, er, qr, f.lower, f.upper, 0.2, 1e-8).x
            qr = np.clip(qr + dq, f.lower, f.upper)
            er, J = evaluate(qr)
            stalled = bool(np.linalg.norm(dq) < 1e-12)
        assert np.array_equal(q, qr) and np.array_equal(e, er)
        # run counts the iteration that finds the error within tolerance
        assert it == (steps if stalled or steps == 50 else steps + 1)


def test_ik_steps_with_active_limits_match_the_qp() -> None:
    """An IK step whose unconstrained step leaves the box: the active-set step lowers the QP's
    objective at least as far as Clarabel's (the damping leaves a nearly free null space)."""
    rng = np.random.default_rng(3)
    ik = DifferentialIK(4, 3)
    used = 0
    for _ in range(60):
        J, e, q = 0.05 * rng.normal(size=(3, 4)), 0.01 * rng.normal(size=3), rng.uniform(-1, 1, 4)
        lo, hi = -1.2 * np.ones(4), 1.2 * np.ones(4)
        fast = ik.step(J, e, q, lo, hi, 0.2, 1e-8)
        slow = ik.step(J, e, q, lo, hi, 0.2, 1e-8, closed_form=False)
        H, c = J.T @ J + 1e-8 * np.eye(4), J.T @ e

        def f(x: np.ndarray, H: np.ndarray = H, c: np.ndarray = c) -> float:
            return float(0.5 * x @ H @ x - c @ x)

        if fast.info.solver == "active-set":
            used += 1
            assert f(fast.x) <= f(slow.x) + 1e-10
            assert np.linalg.norm(J @ (fast.x - slow.x)) < 1e-5
    assert used > 10


@pytest.mark.parametrize("hand_name", ["utah_mit", "allegro"])
def test_batched_and_combined_kinematics_match_pinocchio(hand_name: str) -> None:
    """The batched numpy tips and the one-pass tip and Jacobian against the evaluator's
    separate Pinocchio passes (the pose's placement, the Jacobian's own call)."""
    hand = load_hand(hand_name)
    rng = np.random.default_rng(0)
    for name in hand.finger_names:
        f = hand.finger(name)
        Q = rng.uniform(f.lower, f.upper, size=(20, f.dof))
        tips = f.batch_tips(Q)
        for q, tip in zip(Q, tips, strict=True):
            pose_tip, J_own = f._eval.pose(q)[:3, 3], f._eval.jacobian(q)[:3]
            np.testing.assert_allclose(tip, pose_tip, atol=1e-12)
            one, J = f._eval.tip_and_jacobian(q)  # one Pinocchio pass for both
            np.testing.assert_allclose(one, pose_tip, atol=1e-14)
            np.testing.assert_allclose(J, J_own, atol=1e-14)


@pytest.mark.parametrize(
    "surface",
    [Cylinder(0.05, 0.2), Sphere(0.04), RoundedBox([0.03, 0.04, 0.05], 0.005)],
    ids=["cylinder", "sphere", "box"],
)
def test_batched_signed_distances_match_the_closest_point(surface) -> None:
    """Inside, outside, beyond the rim and caps: the closed forms equal signed_distance."""
    rng = np.random.default_rng(1)
    X = rng.uniform(-0.15, 0.15, size=(400, 3))
    X[:50] *= 0.2  # some inside
    d = surface.signed_distances(X)
    np.testing.assert_allclose(d, [surface.signed_distance(x) for x in X], atol=1e-14)
    assert (d < 0).any() and (d > 0).any()


@pytest.mark.parametrize(
    "surface",
    [
        Cylinder(0.05, 0.2),
        Sphere(0.04),
        RoundedBox([0.03, 0.04, 0.05], 0.005),
        Ellipsoid([0.03, 0.05, 0.08]),
    ],
    ids=["cylinder", "sphere", "box", "ellipsoid"],
)
def test_every_paths_first_touch_at_once_is_each_paths_own(surface) -> None:
    """``first_within_each`` (one distance pass over every path) finds, for each path, the
    same first point within reach, at the same signed distance, as ``signed_distance`` at
    every point of that path alone; paths that start inside, cross and miss."""
    rng = np.random.default_rng(2)
    starts = rng.uniform(-0.15, 0.15, size=(24, 3))
    starts[:4] *= 0.1  # from inside
    ends = -starts + rng.normal(scale=0.02, size=starts.shape)
    ends[-6:] = starts[-6:] + 0.3 * np.sign(starts[-6:])  # away from the body: misses
    t = np.linspace(0.0, 1.0, 41)[None, :, None]
    paths = starts[:, None] + t * (ends - starts)[:, None]
    reach, found = 0.008, 0
    for path, got in zip(paths, surface.first_within_each(paths, reach), strict=True):
        found += touches_first_where_distances_say(surface, path, reach, got)
    assert 4 < found < len(paths)


def test_screening_ranks_as_the_exact_error() -> None:
    """The loose-tolerance task error that ranks the starts is the exact one to 1e-3 of it."""
    from schemas.plan import PlanRequest
    from service.examples import examples_dir
    from service.planning import plan_problem
    from solvers.society.conditioning_agent import ConditioningAgent
    from solvers.society.initial_state import initial_state

    doc = (examples_dir() / "fig4_two_sites.json").read_text()
    agent = ConditioningAgent(plan_problem(PlanRequest.model_validate_json(doc), None))
    state = initial_state(agent.problem)
    exact, loose = agent.model.error(state), agent.model.screen_error(state)
    assert loose.info.iterations < exact.info.iterations
    assert loose.error == pytest.approx(exact.error, rel=1e-3)


@pytest.mark.parametrize("seed", range(4))
def test_task_error_scatter_writes_what_the_block_writes_do(seed: int) -> None:
    """The task-error SOCP's data in one scatter solves to the block-by-block writes' result."""
    import dataclasses

    from solvers.subproblems.task import task_set
    from solvers.subproblems.task_error import TaskError
    from tests.contacts import random_system

    rng = np.random.default_rng(seed)
    system = random_system(rng, 3)
    tasks = task_set([1.0] * 6)
    fast = TaskError(system.shape_key, tasks.size)
    slow = TaskError(system.shape_key, tasks.size)
    assert fast.program.scatter is not None
    slow._program = dataclasses.replace(slow.program, scatter=None)
    for _ in range(2):  # the second solve re-writes the data in place
        a, b = fast.solve(system, tasks), slow.solve(system, tasks)
        np.testing.assert_allclose(a.residuals, b.residuals, atol=1e-12)
        np.testing.assert_allclose(a.forces, b.forces, atol=1e-12)
        system = random_system(rng, 3)


def test_templates_of_one_structure_share_the_pattern_not_the_values() -> None:
    """Two templates built from the same blocks share the cached pattern (no recompute per
    plan) but not their values: each matrix is its own dense assembly."""
    rng = np.random.default_rng(3)
    blocks = [(0, 0, (3, 3)), (3, 1, (2, 4)), (0, 4, (2, 1))]
    a, b = SparseTemplate((5, 5), blocks), SparseTemplate((5, 5), list(blocks))
    assert a._perm is b._perm
    dense = {}
    for t in (a, b):
        M = np.zeros((5, 5))
        for i, (r, c, (h, w)) in enumerate(blocks):
            v = rng.normal(size=(h, w))
            t.set(i, v)
            M[r : r + h, c : c + w] = v
        dense[id(t)] = M
    for t in (a, b):
        assert np.array_equal(t.matrix().toarray(), dense[id(t)])
        assert np.array_equal(t.matrix().data, t.data())
    P = SparseTemplate((4, 4), [(0, 0, (4, 4))], True)
    S = rng.normal(size=(4, 4))
    P.set(0, S)
    assert np.array_equal(P.matrix().toarray(), np.triu(S))

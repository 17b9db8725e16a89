"""Migration step, hand step and differential IK: paths agree, constraints hold, they work."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robot_models.contact import PointContact
from robot_models.surfaces import Cylinder
from solvers.programs.status import SolverOptions, SolveStatus
from solvers.subproblems.contact_system import object_only_system
from solvers.subproblems.hand_step import (
    HandStep,
    conditioning_model,
    fingertip_motion,
    virtual_displacement_search,
    virtual_displacements,
)
from solvers.subproblems.ik import arm_ik, finger_ik, rotation_vector
from solvers.subproblems.migration import ObjectMigration, residual_jacobians
from solvers.subproblems.reach import FingerReach
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError
from tests.contacts import L

PATHS = [
    SolverOptions(solver="osqp", tolerance=1e-9),
    SolverOptions(solver="clarabel"),
    SolverOptions(backend="cvxpy"),
]


def _reach(rng, k: int, n: int = 4, width: float = 0.02) -> FingerReach:
    return FingerReach(
        J=rng.normal(size=(3, n)) * 0.05,
        q=np.zeros(n),
        lower=-width * np.ones(n),
        upper=width * np.ones(n),
        M=rng.normal(size=(3, k)),
    )


def _two_site_problem():
    cyl = Cylinder()
    cs = [
        PointContact(cyl.project([1, 0, 0.0]), 0.5, L),
        PointContact(cyl.project([1, 0.3, 0.02]), 0.5, L),
    ]
    T = task_set([1.0] * 6)
    s = object_only_system(cs)
    te = TaskError(s.shape_key, T.size)
    r = te.solve(s, T)
    dG = np.stack([c.derivative_wrench_matrices() for c in cs])
    return cyl, cs, T, te, r, dG


@pytest.mark.parametrize("with_finger", [False, True])
def test_migration_paths_agree_and_respect_constraints(with_finger: bool) -> None:
    rng = np.random.default_rng(0)
    _, _, _, _, r, dG = _two_site_problem()
    D = residual_jacobians(r, dG, [1])
    reach = [_reach(rng, 2)] if with_finger else [None]
    dofs = [4] if with_finger else [0]
    steps = []
    for opt in PATHS:
        st = ObjectMigration(dofs, opt).solve(r.residuals, D, reach, trust=0.005)
        assert st.info.status == SolveStatus.OPTIMAL, (opt, st.info)
        assert np.all(np.abs(st.steps) <= 0.005 + 1e-7)
        if with_finger:
            rr = reach[0]
            assert rr is not None
            dq = st.joint_steps[0]
            np.testing.assert_allclose(rr.J @ dq, rr.M @ st.steps[0], atol=1e-6)
            assert np.all(dq >= rr.lower - 1e-6) and np.all(dq <= rr.upper + 1e-6)
        steps.append(st.steps)
    for s in steps[1:]:
        np.testing.assert_allclose(s, steps[0], atol=1e-5)


def test_migration_step_lowers_the_true_error() -> None:
    """Fig. 4 in miniature: the migrating site's step (re-projected onto the cylinder,
    task error re-solved) lowers the error the linearization predicted it would."""
    cyl, cs, T, te, r, dG = _two_site_problem()
    D = residual_jacobians(r, dG, [1])
    st = ObjectMigration([0]).solve(r.residuals, D, [None], trust=0.002)
    sp = cs[1].point
    moved = cyl.project(sp.position + st.steps[0, 0] * sp.t1 + st.steps[0, 1] * sp.t2)
    new = te.solve(object_only_system([cs[0], PointContact(moved, 0.5, L)]), T)
    assert st.predicted_error < r.error
    assert new.error < r.error


def test_hand_step_paths_agree_and_respect_constraints() -> None:
    rng = np.random.default_rng(1)
    reach = [_reach(rng, 6), _reach(rng, 6)]
    A = rng.normal(size=(6, 6))
    H, g = A.T @ A + 0.1 * np.eye(6), rng.normal(size=6)
    twists = []
    for opt in PATHS:
        res = HandStep([4, 4], opt).solve(H, g, reach, trust_v=0.01, trust_w=0.05)
        assert res.info.status == SolveStatus.OPTIMAL
        assert np.all(np.abs(res.twist[:3]) <= 0.01 + 1e-7)
        assert np.all(np.abs(res.twist[3:]) <= 0.05 + 1e-7)
        for rr, dq in zip(reach, res.joint_steps, strict=True):
            np.testing.assert_allclose(rr.J @ dq, rr.M @ res.twist, atol=1e-6)
        twists.append(res.twist)
    for t in twists[1:]:
        np.testing.assert_allclose(t, twists[0], atol=1e-5)


def test_fingertip_motion_is_the_rigid_velocity() -> None:
    """Moving the hand by a small twist moves a world-fixed point by -(v + w x p) in it."""
    p = np.array([0.05, 0.02, 0.08])
    xi = np.array([1e-4, -2e-4, 3e-4, 1e-3, -2e-3, 5e-4]) * 1e-2  # second order: ~1e-11
    from robot_models.transforms import inverse, transform_point, twist_exp

    moved = transform_point(inverse(twist_exp(xi)), p)  # same world point, new hand frame
    np.testing.assert_allclose(moved - p, fingertip_motion(p) @ xi, atol=1e-10)


def test_conditioning_model_climbs_an_analytic_field() -> None:
    """Two fingertips in Gaussian fields peaked elsewhere: the step raises sum log f."""
    peaks = np.array([[0.06, 0.02, 0.07], [0.05, -0.03, 0.06]])
    pts = np.array([[0.07, 0.03, 0.08], [0.04, -0.02, 0.07]])
    s2 = 0.02**2

    def field(p, c):
        return np.exp(-np.sum((p - c) ** 2) / (2 * s2))

    f = np.array([field(p, c) for p, c in zip(pts, peaks, strict=True)])
    grads = np.array([-(p - c) / s2 * field(p, c) for p, c in zip(pts, peaks, strict=True)])
    H, g = conditioning_model(pts, f, grads, trust=0.002)
    wide = [
        FingerReach(np.eye(3, 4), np.zeros(4), -np.ones(4), np.ones(4), fingertip_motion(p))
        for p in pts
    ]
    res = HandStep([4, 4]).solve(H, g, wide, trust_v=0.002, trust_w=0.02)
    new = pts + np.array([fingertip_motion(p) @ res.twist for p in pts])
    before = np.sum(np.log(f))
    after = np.sum(np.log([field(p, c) for p, c in zip(new, peaks, strict=True)]))
    assert after > before


def test_virtual_displacement_search_finds_the_best_axis() -> None:
    target = np.array([0, 0.002, 0, 0, 0, 0])

    def err(xi):
        return float(np.linalg.norm(xi - target))

    best, value = virtual_displacement_search(err, err(np.zeros(6)), 0.001, 0.01)
    np.testing.assert_allclose(best, [0, 0.001, 0, 0, 0, 0])
    assert value == pytest.approx(0.001)
    assert virtual_displacements(0.001, 0.01).shape == (12, 6)
    none, v = virtual_displacement_search(err, 0.0, 0.001, 0.01)  # nothing beats 0
    assert none is None and v == 0.0


def test_finger_ik_reaches_reachable_points(utah) -> None:
    f = utah.finger("index")
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = f.lower + rng.uniform(0.1, 0.9, 4) * (f.upper - f.lower)
        x = f.fingertip(q)
        res = finger_ik(f, x)
        assert res.converged and res.status == "converged"
        assert np.linalg.norm(f.fingertip(res.q) - x) < 1e-6
        assert f.within_limits(res.q)


def test_finger_ik_spends_redundancy_on_conditioning(utah) -> None:
    """From the same seed, the conditioning preference ends at least as well conditioned."""
    f = utah.finger("middle")
    rng = np.random.default_rng(3)
    better = 0
    for _ in range(6):
        q = f.lower + rng.uniform(0.2, 0.8, 4) * (f.upper - f.lower)
        x = f.fingertip(q)
        seed = q + rng.normal(0, 0.05, 4)
        a = finger_ik(f, x, q0=seed, condition=True)
        b = finger_ik(f, x, q0=seed, condition=False)
        assert a.converged and b.converged
        better += f.conditioning(a.q).index >= f.conditioning(b.q).index - 1e-12
    assert better >= 5


def test_finger_ik_out_of_reach_says_so(utah) -> None:
    res = finger_ik(utah.finger("index"), [0.0, 0.03, 0.30])
    assert not res.converged and res.status == "unreachable" and res.position_error > 0.1


def test_arm_ik_reaches_poses(any_arm) -> None:
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = any_arm.lower + rng.uniform(0.3, 0.7, any_arm.dof) * (any_arm.upper - any_arm.lower)
        T = any_arm.flange_pose(q)
        res = arm_ik(any_arm, T)
        assert res.converged, res
        np.testing.assert_allclose(any_arm.flange_pose(res.q), T, atol=1e-6)
        assert np.all(res.q >= any_arm.lower - 1e-9) and np.all(res.q <= any_arm.upper + 1e-9)


def test_arm_ik_out_of_reach_says_so(puma) -> None:
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 0.0]
    res = arm_ik(puma, T)
    assert not res.converged and res.status == "unreachable"


def test_rotation_vector_against_scipy() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        rv = Rotation.random(random_state=rng).as_rotvec()
        np.testing.assert_allclose(
            rotation_vector(Rotation.from_rotvec(rv).as_matrix()), rv, atol=1e-9
        )
    near_pi = np.array([0.0, 0.0, np.pi - 1e-9])
    R = Rotation.from_rotvec(near_pi).as_matrix()
    assert np.linalg.norm(rotation_vector(R)) == pytest.approx(np.pi, abs=1e-6)


def test_ik_step_paths_agree(utah) -> None:
    from solvers.subproblems.ik import DifferentialIK

    f = utah.finger("ring")
    q = f.nominal
    J, e = f.jacobian(q), np.array([2e-3, -1e-3, 3e-3])
    pref = np.array([0.01, -0.02, 0.0, 0.01])
    steps = []
    for opt in PATHS:
        sol = DifferentialIK(4, 3, opt).step(J, e, q, f.lower, f.upper, 0.05, 1e-6, pref, 1e-2)
        assert sol.info.status == SolveStatus.OPTIMAL
        steps.append(sol.x)
    for s in steps[1:]:
        np.testing.assert_allclose(s, steps[0], atol=1e-6)


def test_finger_ik_through_cvxpy_reaches_too(utah) -> None:
    f = utah.finger("index")
    x = f.fingertip(f.nominal + 0.1)
    res = finger_ik(f, x, options=SolverOptions(backend="cvxpy"), condition=False)
    assert res.converged


def test_qp_cvxpy_problems_are_dpp() -> None:
    from solvers.subproblems.ik import DifferentialIK

    assert ObjectMigration([0, 4]).build_cvxpy(12).is_dpp()
    assert HandStep([4, 3]).build_cvxpy().is_dpp()
    assert DifferentialIK(4, 3).build_cvxpy().is_dpp()


def test_a_tiny_time_limit_is_a_status_not_an_exception() -> None:
    rng = np.random.default_rng(0)
    from tests.contacts import random_system

    s = random_system(rng, 4)
    T = task_set([1.0] * 6)
    res = TaskError(s.shape_key, T.size, SolverOptions(time_limit_s=1e-9)).solve(s, T)
    assert res.info.status == SolveStatus.TIME_LIMIT
    qp = ObjectMigration([0], SolverOptions(solver="osqp", time_limit_s=1e-9))
    _, _, _, _, r, dG = _two_site_problem()
    st = qp.solve(r.residuals, residual_jacobians(r, dG, [1]), [None], 0.01)
    assert st.info.status in (SolveStatus.TIME_LIMIT, SolveStatus.OPTIMAL)

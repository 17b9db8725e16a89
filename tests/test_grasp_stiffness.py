"""The grasp's stiffness response and grips that hold through pushes: closed-form cases,
the spring potential's gradient (a second formulation), and both solver paths."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.contact import PointContact
from robot_models.surfaces import Sphere
from solvers.errors import SubproblemError
from solvers.programs.status import SolverOptions, SolveStatus
from solvers.subproblems.contact_system import object_only_system
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.grasp_stiffness import (
    contact_stiffnesses,
    grasp_stiffness,
    stiffness_response,
)

CVX = SolverOptions(solver="clarabel", backend="cvxpy")
G0 = 9.81


def _contacts(points, mu: float = 0.5, scale: float = 0.04) -> list[PointContact]:
    s = Sphere(0.04)
    return [PointContact(s.project(np.asarray(p, float)), mu, scale) for p in points]


def _sphere_contacts(points, mu: float = 0.5, f_max: float = 100.0, scale: float = 0.04):
    return object_only_system(_contacts(points, mu, scale), f_max)


def _antipodal(mu: float = 0.5, f_max: float = 100.0):
    return _sphere_contacts([(0.1, 0, 0), (-0.1, 0, 0)], mu, f_max)


def _random_system(rng: np.random.Generator, n: int, scale: float = 0.04):
    pts = rng.normal(size=(n, 3))
    return _sphere_contacts(pts, 0.6, 100.0, scale)


def test_a_push_through_the_centre_is_shared_equally_by_symmetric_isotropic_contacts() -> None:
    """Three contacts 120 deg apart on the equator, K = k I: a push along z (their common
    tangent) moves the object by F / (3 k) and each contact carries F / 3 of it, all
    tangential; the split does not depend on k."""
    a = np.radians([0.0, 120.0, 240.0])
    contacts = _contacts(np.c_[np.cos(a), np.sin(a), np.zeros(3)])
    system = object_only_system(contacts, 100.0)
    F = 3.0
    for k in (100.0, 1000.0):
        K = contact_stiffnesses([k] * 3, [k] * 3)
        r = stiffness_response(system, K, [[0, 0, F, 0, 0, 0]])
        world = np.einsum("iab,ib->ia", [c.force_frame for c in contacts], r.increments[0])
        np.testing.assert_allclose(world, np.tile([0, 0, F / 3], (3, 1)), atol=1e-9)
        np.testing.assert_allclose(r.twists[0, :3], [0, 0, F / (3 * k)], atol=1e-12)
        assert r.balanced


@pytest.mark.parametrize("n", [3, 4, 6])
def test_the_increments_balance_the_load_and_minimize_the_spring_potential(n: int) -> None:
    """For random contacts and stiffnesses: sum_i G_i dF_i = dw (equilibrium), dF_i = K_i G_i'
    xi for one twist xi, and xi is the stationary point of the potential
    U(xi) = 1/2 sum_i (G_i' xi)' K_i (G_i' xi) - dw' xi (its finite-difference gradient is 0)."""
    rng = np.random.default_rng(n)
    system = _random_system(rng, n)
    K = contact_stiffnesses(rng.uniform(200, 800, n), rng.uniform(50, 300, n))
    W = rng.normal(size=(4, 6))
    r = stiffness_response(system, K, W)
    assert r.balanced
    np.testing.assert_allclose(np.einsum("iab,jib->ja", system.G, r.increments), W, atol=1e-9)

    def U(xi: np.ndarray, w: np.ndarray) -> float:
        d = np.einsum("iba,b->ia", system.G, xi)
        return 0.5 * float(np.einsum("ia,iab,ib->", d, K, d)) - float(w @ xi)

    h = 1e-7
    for xi, w in zip(r.twists, W, strict=True):
        grad = [(U(xi + h * e, w) - U(xi - h * e, w)) / (2 * h) for e in np.eye(6)]
        np.testing.assert_allclose(grad, 0.0, atol=1e-5 * np.linalg.norm(w))
    np.testing.assert_allclose(
        r.increments, np.einsum("iab,icb,jc->jia", K, system.G, r.twists), atol=1e-12
    )


def test_the_split_does_not_depend_on_the_torque_scale() -> None:
    """G's torque rows over a torque scale change the twist's rotation units, not dF."""
    rng = np.random.default_rng(7)
    pts = rng.normal(size=(4, 3))
    a, b = _sphere_contacts(pts, scale=0.04), _sphere_contacts(pts, scale=0.2)
    K = contact_stiffnesses([400.0] * 4, [150.0] * 4)
    w = np.array([1.0, -2.0, 0.5, 0.0, 0.0, 0.0])  # a force through the centre
    ra, rb = stiffness_response(a, K, [w]), stiffness_response(b, K, [w])
    np.testing.assert_allclose(ra.increments, rb.increments, atol=1e-9)


def test_two_point_contacts_cannot_resist_a_torque_about_their_line() -> None:
    """Two antipodal point contacts: the rotation about their line is free (K_g has rank
    5), so a torque about it is not balanced at all, while a push along it is."""
    system = _antipodal()
    K = contact_stiffnesses([400.0, 400.0], [100.0, 100.0])
    assert np.linalg.matrix_rank(grasp_stiffness(system, K), tol=1e-6) == 5
    r = stiffness_response(system, K, [[0, 0, 0, 1.0, 0, 0], [1.0, 0, 0, 0, 0, 0]])
    assert r.residual[0] == pytest.approx(1.0)
    assert r.residual[1] == pytest.approx(0.0, abs=1e-9)
    assert not r.balanced


def test_bad_stiffness_input_is_a_typed_error() -> None:
    system = _antipodal()
    with pytest.raises(SubproblemError):
        contact_stiffnesses([400.0, -1.0], [100.0, 100.0])
    with pytest.raises(SubproblemError):
        stiffness_response(system, np.eye(3)[None].repeat(3, 0), [[0] * 6])
    with pytest.raises(SubproblemError):
        stiffness_response(system, contact_stiffnesses([1.0, 1.0], [1.0, 1.0]), [[np.nan] * 6])


def _push_cases(system, K, mass: float, a: float) -> np.ndarray:
    pushes = np.zeros((6, 6))
    pushes[:, :3] = mass * a * np.vstack([np.eye(3), -np.eye(3)])
    return stiffness_response(system, K, pushes).increments


@pytest.mark.parametrize("options", [SolverOptions(), CVX], ids=["direct", "cvxpy"])
@pytest.mark.parametrize(
    ("mass", "mu", "safety", "f_min", "a"),
    [(0.1, 0.5, 1.5, 1.0, 10.0), (0.3, 0.8, 1.0, 0.0, 5.0), (0.05, 0.3, 1.2, 3.0, 10.0)],
)
def test_an_antipodal_grip_sized_for_pushes_has_the_closed_form_squeeze(
    options: SolverOptions, mass: float, mu: float, safety: float, f_min: float, a: float
) -> None:
    """Two fingers at +-x (K = k I) hold m g along z and must hold through pushes of m a
    along +-x, +-y, +-z. Each push is split in halves; the worst cases are the push along
    +z (tangential (m g + m a) / 2 per finger) and along +-x (one finger's normal force
    drops by m a / 2), so f_n = max(f_min + m a / 2, s (m g + m a) / (2 mu),
    s m g / (2 mu) + m a / 2)."""
    system = _antipodal(mu)
    K = contact_stiffnesses([300.0, 300.0], [300.0, 300.0])
    D = _push_cases(system, K, mass, a)
    w = np.array([0.0, 0.0, mass * G0, 0.0, 0.0, 0.0])
    grip = GraspForceOptimization(system.shape_key, "grip", options, cases=6)
    res = grip.solve(system, w, f_min, safety, D)
    assert res.info.status == SolveStatus.OPTIMAL
    mg, ma = mass * G0, mass * a
    fn = max(f_min + ma / 2, safety * (mg + ma) / (2 * mu), safety * mg / (2 * mu) + ma / 2)
    np.testing.assert_allclose(res.forces[:, 0], [fn, fn], rtol=1e-5)
    np.testing.assert_allclose(system.wrench(res.forces), w, atol=1e-6)
    # every case's forces lie in the true cones with room to spare (safety >= 1)
    assert res.case_margin >= -1e-6
    # without the cases the squeeze is the weight's alone, smaller
    plain = GraspForceOptimization(system.shape_key, "grip", options).solve(
        system, w, f_min, safety
    )
    assert plain.forces[0, 0] < fn - 1e-3


def test_the_two_paths_agree_with_cases_on_random_grasps() -> None:
    rng = np.random.default_rng(3)
    for n in (3, 4, 5):
        system = _random_system(rng, n)
        K = contact_stiffnesses(rng.uniform(300, 600, n), rng.uniform(100, 300, n))
        D = _push_cases(system, K, 0.2, 10.0)
        w = np.r_[0.0, 0.0, 0.2 * G0, 0.0, 0.0, 0.0]
        a = GraspForceOptimization(system.shape_key, "grip", cases=6).solve(system, w, 1.0, 1.5, D)
        b = GraspForceOptimization(system.shape_key, "grip", CVX, cases=6).solve(
            system, w, 1.0, 1.5, D
        )
        assert a.info.status == b.info.status
        if a.info.status.usable:
            np.testing.assert_allclose(a.forces, b.forces, atol=2e-4 * np.abs(a.forces).max())


def test_a_push_beyond_the_capability_is_infeasible() -> None:
    """The weight alone fits a 2 N force limit; the weight plus a 1 g push does not."""
    system = _antipodal(0.5, f_max=2.0)
    K = contact_stiffnesses([300.0, 300.0], [300.0, 300.0])
    w = np.array([0.0, 0.0, 0.1 * G0, 0.0, 0.0, 0.0])
    grip = GraspForceOptimization(system.shape_key, "grip", cases=6)
    assert grip.solve(system, w, 0.0, 1.5, np.zeros((6, 2, 3))).info.status.usable
    res = grip.solve(system, w, 0.0, 1.5, _push_cases(system, K, 0.1, 10.0))
    assert res.info.status == SolveStatus.INFEASIBLE


def test_cases_are_checked() -> None:
    system = _antipodal()
    with pytest.raises(SubproblemError):
        GraspForceOptimization(system.shape_key, "min_internal", cases=2)
    grip = GraspForceOptimization(system.shape_key, "grip", cases=2)
    with pytest.raises(SubproblemError):
        grip.solve(system, np.zeros(6), 0.0, 1.0, np.zeros((3, 2, 3)))
    assert GraspForceOptimization(system.shape_key, "grip", CVX, cases=2).build_cvxpy().is_dpp()

"""Subproblems on contact sets whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.contact import PointContact
from robot_models.surfaces import Cylinder, Sphere
from solvers.errors import DegenerateTaskError
from solvers.programs.status import SolveStatus
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.contact_system import object_only_system
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.metrics import grasp_metrics
from solvers.subproblems.rank import wrench_rank
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError
from tests.contacts import L, equator, system_on

E = np.eye(6)


def test_antipodal_sphere_contacts_miss_only_the_axial_torque() -> None:
    """Two antipodal contacts on a sphere: rank 5; every pure force and the two other
    torques are producible, the torque about their common axis is not."""
    s = system_on(Sphere(0.04), [[1, 0, 0], [-1, 0, 0]])
    assert wrench_rank(s) == 5
    cap = WrenchCapability(s.shape_key)
    for j in (0, 1, 2, 4, 5):
        for sign in (1, -1):
            assert cap.solve(s, sign * E[j]).value > 1e-3, (j, sign)
    for sign in (1, -1):
        res = cap.solve(s, sign * E[3])
        assert res.info.status == SolveStatus.OPTIMAL
        assert abs(res.value) < 1e-7


@pytest.mark.parametrize("mu", [0.01, 0.3, 1.0])
def test_three_contacts_at_120_degrees_close_for_any_friction(mu: float) -> None:
    m = grasp_metrics(object_only_system(equator([0, 120, 240], mu)))
    assert m.wrench_rank == 6 and m.force_closure and m.epsilon > 0


def test_three_contacts_at_120_degrees_without_friction_do_neither() -> None:
    m = grasp_metrics(object_only_system(equator([0, 120, 240], 0.0)))
    assert m.wrench_rank < 6 and not m.force_closure and m.epsilon == 0


# Contacts at 0, 45 and 90 deg push along 180, 225 and 270 deg. With cone half-angle
# atan(mu) the in-plane pushing directions fill [180 - phi, 270 + phi], which positively
# spans the plane iff its complement's 270 - 2 phi is below 180: phi > 45 deg, mu > 1.
MU_STAR = 1.0


@pytest.mark.parametrize("mu,closes", [(MU_STAR * 0.97, False), (MU_STAR * 1.03, True)])
def test_quarter_arc_contacts_close_only_above_mu_star(mu: float, closes: bool) -> None:
    m = grasp_metrics(object_only_system(equator([0, 45, 90], mu)))
    assert m.wrench_rank == 6
    assert m.force_closure is closes
    assert (m.epsilon > 0) is closes


def test_task_inside_the_capability_has_zero_error() -> None:
    """Six contacts at +-x, +-y, +-z of a sphere easily resist a small isotropic task."""
    pts = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    s = system_on(Sphere(0.04), pts, mu=0.5)
    T = task_set([0.05] * 6)
    res = TaskError(s.shape_key, T.size).solve(s, T)
    assert res.info.status == SolveStatus.OPTIMAL
    assert res.error < 1e-6


def test_pushing_too_hard_leaves_the_excess() -> None:
    """One contact at +x (unit normal bound): asked for 2 N along -x it gives 1 N."""
    s = system_on(Sphere(0.04), [[1, 0, 0]])
    T = task_set([0] * 6, anticipated=[-2, 0, 0, 0, 0, 0])
    res = TaskError(s.shape_key, T.size).solve(s, T)
    np.testing.assert_allclose(res.residuals[0], [-1, 0, 0, 0, 0, 0], atol=1e-6)
    assert res.error == pytest.approx(1.0, abs=1e-6)


def test_a_contact_cannot_pull() -> None:
    s = system_on(Sphere(0.04), [[1, 0, 0]])
    T = task_set([0] * 6, anticipated=[1, 0, 0, 0, 0, 0])
    res = TaskError(s.shape_key, T.size).solve(s, T)
    assert res.error == pytest.approx(1.0, abs=1e-6)


def test_lateral_task_residual_by_hand() -> None:
    """Contact at +x of a sphere of radius r = L, mu = 0.5, f_n <= 1, asked for 2 N along y.
    Producible: (-f_n, f_y, 0; 0, 0, f_y) with |f_y| <= f_n / 2. The residual
    f_n^2 + (f_y - 2)^2 + f_y^2 is least on f_y = f_n / 2 at f_n = 2/3: sqrt(10/3)."""
    s = system_on(Sphere(L), [[1, 0, 0]], mu=0.5)
    T = task_set([0] * 6, anticipated=[0, 2, 0, 0, 0, 0])
    for model in ("socp",):
        res = TaskError(s.shape_key, T.size, model=model).solve(s, T)
        assert res.error == pytest.approx(np.sqrt(10 / 3), abs=1e-5)
        np.testing.assert_allclose(res.forces[0, 0], [2 / 3, 1 / 3, 0.0], atol=1e-5)


def test_paper_model_on_a_single_contact() -> None:
    """The paper's E = T - sum mag_i b_i: inside the capability along every basis vector
    nothing is left; a task component outside the contact's span stays whole."""
    s = system_on(Sphere(L), [[1, 0, 0]], mu=0.5)
    T = task_set([0] * 6, anticipated=[-0.1, 0, 0, 0, 0, 0.3])
    res = TaskError(s.shape_key, T.size, model="paper").solve(s, T)
    from solvers.subproblems.rank import wrench_space_basis

    B = wrench_space_basis(s)
    outside = T.wrenches[0] - B @ (B.T @ T.wrenches[0])
    assert res.error >= np.linalg.norm(outside) - 1e-9
    assert res.info.status == SolveStatus.OPTIMAL


def test_task_set_is_both_senses_plus_the_load() -> None:
    T = task_set([1, 0, 0, 0, 0, 2], anticipated=[0, 0, 5, 0, 0, 0])
    expected = {(1, 0, 5, 0, 0, 0), (-1, 0, 5, 0, 0, 0), (0, 0, 5, 0, 0, 2), (0, 0, 5, 0, 0, -2)}
    assert {tuple(w) for w in T.wrenches} == expected
    with pytest.raises(DegenerateTaskError):
        task_set([0] * 6)


def test_world_frame_task_is_rotated_into_the_object() -> None:
    R = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # object x = world y
    T = task_set([0] * 6, anticipated=[0, 1, 0, 0, 0, 0], R_object_world=R.T)
    np.testing.assert_allclose(T.wrenches[0], [1, 0, 0, 0, 0, 0], atol=1e-15)


def test_unbalanceable_load_is_an_infeasible_status() -> None:
    """A single contact cannot pull: the balancing SOCP reports infeasible, no exception."""
    s = system_on(Sphere(0.04), [[1, 0, 0]])
    for obj in ("min_internal", "max_margin"):
        res = GraspForceOptimization(s.shape_key, obj).solve(s, [1.0, 0, 0, 0, 0, 0])
        assert res.info.status == SolveStatus.INFEASIBLE


def test_balancing_forces_hold_the_load() -> None:
    """Three contacts at 120 deg hold a vertical load: forces balance it inside the cones;
    the margin objective is at least as far from slipping as the least-force one."""
    s = object_only_system(equator([0, 120, 240], 0.8))
    w = [0, 0, 0.3, 0, 0, 0]
    a = GraspForceOptimization(s.shape_key, "min_internal").solve(s, w)
    b = GraspForceOptimization(s.shape_key, "max_margin").solve(s, w)
    for res in (a, b):
        assert res.info.status == SolveStatus.OPTIMAL
        np.testing.assert_allclose(s.wrench(res.forces), w, atol=1e-7)
        assert np.all(np.hypot(res.forces[:, 1], res.forces[:, 2]) <= 0.8 * res.forces[:, 0] + 1e-7)
    assert b.margin >= a.margin - 1e-7
    # By symmetry the least-force solution shares the load: f_z = 0.1 each, pushing just
    # enough (f_n = 0.1 / 0.8) for the friction to carry it.
    np.testing.assert_allclose(np.sort(np.abs(a.forces[:, 2])), [0.1] * 3, atol=1e-6)
    np.testing.assert_allclose(a.forces[:, 0], [0.125] * 3, atol=1e-6)


def test_gradient_matches_finite_differences() -> None:
    """d||E||/ds from the duals against central differences of re-solved errors."""
    rng = np.random.default_rng(7)
    cyl = Cylinder()
    for trial in range(4):
        contacts = [
            PointContact(
                cyl.project(np.array([*rng.normal(size=2), rng.uniform(-0.05, 0.05)])), 0.4, L
            )
            for _ in range(1 + trial % 2)
        ]
        T = task_set([0.6] * 6, anticipated=rng.normal(size=6) * 0.2)
        s = object_only_system(contacts)
        te = TaskError(s.shape_key, T.size)
        res = te.solve(s, T)
        dG = np.stack([c.derivative_wrench_matrices() for c in contacts])
        g = res.gradient(dG)
        eps = 1e-6
        for i, c in enumerate(contacts):
            for k, t in enumerate((c.point.t1, c.point.t2)):
                vals = []
                for sg in (1, -1):
                    moved = list(contacts)
                    moved[i] = PointContact(cyl.project(c.point.position + sg * eps * t), 0.4, L)
                    vals.append(te.solve(object_only_system(moved), T).error)
                num = (vals[0] - vals[1]) / (2 * eps)
                assert g[i, k] == pytest.approx(num, rel=2e-3, abs=2e-4), (trial, i, k)

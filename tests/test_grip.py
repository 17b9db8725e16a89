"""Grip forces that hold: the ``grip`` objective against closed-form answers, and the paper's
error model giving forces the migration can linearize."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.contact import PointContact
from robot_models.surfaces import Cylinder, Sphere
from solvers.errors import SubproblemError
from solvers.programs.status import SolverOptions, SolveStatus
from solvers.subproblems.contact_system import object_only_system
from solvers.subproblems.grasp_forces import GraspForceOptimization
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError

CVX = SolverOptions(solver="clarabel", backend="cvxpy")


def _antipodal(mu: float, f_max: float = 100.0):
    s = Sphere(0.04)
    cs = [PointContact(s.project(np.array([x, 0.0, 0.0])), mu, 0.04) for x in (0.1, -0.1)]
    return object_only_system(cs, f_max)


@pytest.mark.parametrize("options", [SolverOptions(), CVX], ids=["direct", "cvxpy"])
@pytest.mark.parametrize(
    ("mass", "mu", "safety", "f_min"),
    [(0.1, 0.5, 1.0, 0.0), (0.1, 0.5, 2.0, 0.0), (0.1, 0.5, 1.5, 5.0), (0.3, 0.8, 1.2, 0.5)],
)
def test_two_antipodal_fingers_hold_a_weight_with_the_closed_form_squeeze(
    options: SolverOptions, mass: float, mu: float, safety: float, f_min: float
) -> None:
    """Two fingers at +-x holding m g against gravity (-z): each carries m g / 2 by friction,
    so f_n = max(f_min, safety m g / (2 mu)) and f_t = m g / 2, the least squeeze that keeps
    both forces inside the cones of mu / safety."""
    system = _antipodal(mu)
    w = np.array([0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0])  # what the fingers exert
    res = GraspForceOptimization(system.shape_key, "grip", options).solve(system, w, f_min, safety)
    assert res.info.status == SolveStatus.OPTIMAL
    fn = max(f_min, safety * mass * 9.81 / (2 * mu))
    np.testing.assert_allclose(res.forces[:, 0], [fn, fn], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(
        np.linalg.norm(res.forces[:, 1:], axis=1), mass * 9.81 / 2, rtol=1e-5
    )
    np.testing.assert_allclose(system.wrench(res.forces), w, atol=1e-6)
    # the margin is reported against the true cones: mu f_n - |f_t|
    assert res.margin == pytest.approx(mu * fn - mass * 9.81 / 2, rel=1e-4, abs=1e-6)


def test_a_grip_beyond_the_capability_is_infeasible_not_invented() -> None:
    """When the force limit cannot carry the squeeze, the solve says infeasible."""
    system = _antipodal(0.5, f_max=0.5)  # f_n <= 0.5 N but 0.98 N are needed per finger
    w = np.array([0.0, 0.0, 0.1 * 9.81, 0.0, 0.0, 0.0])
    res = GraspForceOptimization(system.shape_key, "grip").solve(system, w, 0.0, 1.0)
    assert res.info.status == SolveStatus.INFEASIBLE


def test_grip_parameters_are_checked() -> None:
    """Negative normal forces, safety factors below 1 and grip data on another objective
    are typed errors."""
    system = _antipodal(0.5)
    grip = GraspForceOptimization(system.shape_key, "grip")
    with pytest.raises(SubproblemError):
        grip.solve(system, np.zeros(6), -1.0, 1.0)
    with pytest.raises(SubproblemError):
        grip.solve(system, np.zeros(6), 1.0, 0.5)
    with pytest.raises(SubproblemError):
        GraspForceOptimization(system.shape_key, "min_internal").solve(system, np.zeros(6), 1.0)


def test_the_grip_form_is_dpp() -> None:
    system = _antipodal(0.5)
    assert GraspForceOptimization(system.shape_key, "grip", CVX).build_cvxpy().is_dpp()


def test_the_paper_models_forces_produce_the_removed_task_components() -> None:
    """The paper's model's forces f^k satisfy sum_i G_i f_i^k = T_k - e_k, so the migration's
    linearization exists for it too (it used to be NaN)."""
    cyl = Cylinder(0.0508, 0.2)
    us = np.radians([90.0, -80.0, -100.0, 180.0])
    vs = [0.0, 0.03, -0.03, 0.0]
    cs = [PointContact(cyl.point_at(u, v), 0.5, 0.0508) for u, v in zip(us, vs, strict=True)]
    system = object_only_system(cs, 1.0)
    tasks = task_set(np.ones(6))
    res = TaskError(system.shape_key, tasks.size, model="paper").solve(system, tasks)
    assert np.all(np.isfinite(res.forces))
    produced = np.einsum("nij,knj->ki", system.G, res.forces)
    np.testing.assert_allclose(produced, tasks.wrenches - res.residuals, atol=1e-6)
    assert res.error < np.linalg.norm(tasks.wrenches)  # this grasp removes part of the task

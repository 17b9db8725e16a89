"""Invariances of the subproblems (hypothesis): rigid motions, reordering, finiteness."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_models.contact import PointContact
from robot_models.surfaces import Cylinder, Sphere
from solvers.subproblems.capability import WrenchCapability
from solvers.subproblems.contact_system import object_only_system
from solvers.subproblems.metrics import grasp_metrics
from solvers.subproblems.task import task_set
from solvers.subproblems.task_error import TaskError
from tests.contacts import L, rotated

quaternions = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1
)


def rotation(q) -> np.ndarray:
    x, y, z, w = np.asarray(q) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def contacts_from(seed: int, n: int, mu: float) -> list[PointContact]:
    rng = np.random.default_rng(seed)
    shape = Sphere(0.04) if seed % 2 else Cylinder()
    return [PointContact(shape.project(rng.normal(size=3)), mu, L) for _ in range(n)]


def rot6(R: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.concatenate([R @ w[:3], R @ w[3:]])


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 4), mu=st.floats(0.1, 1.0), q=quaternions)
def test_rigid_motion_leaves_errors_capabilities_and_metrics_unchanged(seed, n, mu, q) -> None:
    """Rotating contacts and task together (about the object's centre) changes nothing."""
    R = rotation(q)
    cs = contacts_from(seed, n, mu)
    moved = [PointContact(p, mu, L) for p in rotated([c.point for c in cs], R)]
    a, b = object_only_system(cs), object_only_system(moved)
    rng = np.random.default_rng(seed + 1)
    omega_t = rng.normal(size=6) * 0.3
    T = task_set([0.7] * 6, omega_t)
    Tm = task_set([0.7] * 6, omega_t, R_object_world=R)  # rotated task set
    te = TaskError(a.shape_key, T.size)
    ea, eb = te.solve(a, T), te.solve(b, Tm)
    assert np.isfinite(ea.error) and abs(ea.error - eb.error) < 1e-6 * (1 + ea.error)
    d = rng.normal(size=6)
    cap = WrenchCapability(a.shape_key)
    assert abs(cap.solve(a, d).value - cap.solve(b, rot6(R, d)).value) < 1e-6
    ma, mb = grasp_metrics(a), grasp_metrics(b)
    assert ma.wrench_rank == mb.wrench_rank
    assert abs(ma.min_singular_value - mb.min_singular_value) < 1e-9
    assert abs(ma.closure_margin - mb.closure_margin) < 1e-6


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 4), perm_seed=st.integers(0, 100))
def test_reordering_contacts_changes_nothing(seed, n, perm_seed) -> None:
    cs = contacts_from(seed, n, 0.5)
    perm = np.random.default_rng(perm_seed).permutation(n)
    a, b = object_only_system(cs), object_only_system([cs[i] for i in perm])
    T = task_set([1.0] * 6)
    te = TaskError(a.shape_key, T.size)
    ra, rb = te.solve(a, T), te.solve(b, T)
    assert abs(ra.error - rb.error) < 1e-6 * (1 + ra.error)
    assert grasp_metrics(a).wrench_rank == grasp_metrics(b).wrench_rank
    assert abs(grasp_metrics(a).epsilon - grasp_metrics(b).epsilon) < 1e-9


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 4),
    mu=st.floats(0.0, 2.0),
    stability=st.lists(st.floats(0, 10), min_size=6, max_size=6),
    load=st.lists(st.floats(-10, 10), min_size=6, max_size=6),
)
def test_outputs_are_finite(seed, n, mu, stability, load) -> None:
    if not any(stability) and not any(load):
        return
    s = object_only_system(contacts_from(seed, n, mu))
    T = task_set(stability, load)
    for model in ("socp", "paper"):
        r = TaskError(s.shape_key, T.size, model=model).solve(s, T)
        assert r.info.status.usable
        assert np.isfinite(r.error) and np.all(np.isfinite(r.residuals))
        assert r.error <= np.linalg.norm(T.wrenches) + 1e-6  # never worse than no contact
    m = grasp_metrics(s)
    assert all(np.isfinite([m.epsilon, m.min_singular_value, m.isotropy, m.closure_margin]))


finite = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(x=st.lists(finite, min_size=3, max_size=3).map(np.array), mu=st.floats(0.0, 3.0))
def test_surfaces_and_contacts_give_finite_outputs(x, mu) -> None:
    """Any query point gives a finite closest point, frame, derivatives and wrenches."""
    from robot_models.surfaces import Ellipsoid, RoundedBox

    for shape in (
        Sphere(0.04),
        Cylinder(),
        Ellipsoid([0.05, 0.03, 0.02]),
        RoundedBox([0.05, 0.03, 0.02], 0.008),
    ):
        sp = shape.project(0.2 * x)
        c = PointContact(sp, mu, L)
        for arr in (
            sp.position,
            sp.frame,
            sp.dn_ds,
            sp.dt1_ds,
            c.wrench_matrix,
            c.derivative_wrench_matrices(),
            c.wrench_basis().basis,
        ):
            assert np.all(np.isfinite(arr))


@settings(max_examples=40, deadline=None)
@given(frac=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4))
def test_kinematics_give_finite_outputs(frac) -> None:
    """Any configuration within the limits: finite tip, Jacobian, conditioning."""
    from robot_models.registry import load_hand

    f = load_hand("utah_mit").finger("thumb")
    q = f.lower + np.array(frac) * (f.upper - f.lower)
    c = f.conditioning(q)
    assert np.all(np.isfinite(f.fingertip(q))) and np.all(np.isfinite(f.jacobian(q)))
    assert np.isfinite(c.weight) and np.isfinite(c.index) and np.all(c.singular_values >= 0)

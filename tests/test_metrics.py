"""Grasp quality metrics against independent computations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from robot_models.surfaces import Sphere
from solvers.subproblems.contact_system import object_only_system
from solvers.subproblems.metrics import edge_wrenches, epsilon_l1, grasp_metrics
from tests.contacts import equator, system_on


def brute_force_epsilon(W: np.ndarray) -> float:
    """Distance from the origin to the hull boundary by enumerating every hyperplane through
    6 of the points (no Qhull): the minimum of 1/||a|| over supporting planes a.x = 1."""
    pts = W.T
    best = np.inf
    for idx in itertools.combinations(range(len(pts)), 6):
        P = pts[list(idx)]
        if abs(np.linalg.det(P)) < 1e-12:
            continue
        a = np.linalg.solve(P, np.ones(6))
        h = pts @ a
        if np.all(h <= 1 + 1e-9):
            best = min(best, 1.0 / np.linalg.norm(a))
        elif np.all(h >= 1 - 1e-9):
            return 0.0  # a facet separates the origin from the hull
    return float(best)


@pytest.mark.parametrize("case", ["120deg", "sphere"])
def test_epsilon_against_brute_force_facets(case: str) -> None:
    if case == "120deg":
        s = object_only_system(equator([0, 120, 240], 0.5))
    else:
        s = system_on(Sphere(0.04), [[1, 0.2, 0.1], [-0.5, 1, -0.3], [-0.4, -0.9, 0.5]], 0.7)
    eps = epsilon_l1(s, edges=4)
    assert eps > 0
    assert eps == pytest.approx(brute_force_epsilon(edge_wrenches(s, 4)), rel=1e-9)


def test_epsilon_is_zero_without_closure() -> None:
    s = object_only_system(equator([0, 45, 90], 0.5))
    assert epsilon_l1(s, edges=4) == 0.0
    assert brute_force_epsilon(edge_wrenches(s, 4)) == 0.0


def test_more_pyramid_edges_approach_the_cone_from_inside() -> None:
    """The inscribed pyramid grows with its edge count, so epsilon does not decrease much
    and stays below the exact-cone value approached by many edges."""
    s = object_only_system(equator([0, 120, 240], 0.5))
    e = [epsilon_l1(s, k) for k in (4, 8, 16, 32)]
    assert e[1] >= e[0] - 1e-12 and e[2] >= e[1] - 1e-12 and e[3] >= e[2] - 1e-12
    assert e[3] - e[2] < e[1] - e[0]


def test_singular_values_and_isotropy() -> None:
    """Three equator contacts at 120 deg: G's singular values by symmetry."""
    s = object_only_system(equator([0, 120, 240], 0.5))
    m = grasp_metrics(s)
    G = np.concatenate(list(s.G), axis=1)
    sv = np.linalg.svd(G, compute_uv=False)
    assert m.min_singular_value == pytest.approx(sv[5])
    assert m.isotropy == pytest.approx(sv[5] / sv[0])

"""Random subproblem instances: valid grasps of 1 to n contacts and the fingers following
them (the solver comparison and the benchmarks share them)."""

from __future__ import annotations

import numpy as np

from robot_models.contact import PointContact
from robot_models.surfaces import Cylinder, Sphere
from solvers.subproblems.contact_system import ContactSystem, from_contacts
from solvers.subproblems.reach import FingerReach

L = 0.0508  # [m] torque scale: the paper's cylinder radius


def random_grasp(rng: np.random.Generator, n: int) -> tuple[ContactSystem, list[PointContact]]:
    """n contacts at random points of a sphere or the paper's cylinder, random friction,
    random well-conditioned capability ellipsoids."""
    shape = Sphere(0.04) if rng.uniform() < 0.5 else Cylinder()
    contacts = [
        PointContact(shape.project(rng.normal(size=3)), float(rng.uniform(0.3, 1.0)), L)
        for _ in range(n)
    ]
    A = []
    for _ in range(n):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        A.append(np.diag(1.0 / rng.uniform(0.5, 2.0, 3)) @ Q.T)
    return from_contacts(contacts, "ellipsoid", A=np.array(A)), contacts


def random_reach(rng: np.random.Generator, n: int, k: int) -> list[FingerReach]:
    """n 4-joint fingers following k step variables, joints within +-0.1 rad."""
    return [
        FingerReach(
            rng.normal(size=(3, 4)) * 0.05,
            np.zeros(4),
            -0.1 * np.ones(4),
            0.1 * np.ones(4),
            rng.normal(size=(3, k)),
        )
        for _ in range(n)
    ]

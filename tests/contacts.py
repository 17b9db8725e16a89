"""Contact systems for the subproblem tests, built from real surfaces."""

from __future__ import annotations

import numpy as np

from robot_models.contact import PointContact
from robot_models.surfaces import Cylinder, Sphere, Surface
from robot_models.surfaces.base import SurfacePoint
from solvers.subproblems.contact_system import ContactSystem, object_only_system

L = 0.0508


def equator(angles_deg, mu: float, shape: Surface | None = None) -> list[PointContact]:
    shape = shape or Cylinder()
    return [
        PointContact(shape.project([np.cos(a), np.sin(a), 0.0]), mu, L)
        for a in np.radians(angles_deg)
    ]


def system_on(shape: Surface, points, mu: float = 0.5) -> ContactSystem:
    return object_only_system(
        [PointContact(shape.project(np.asarray(p, float)), mu, L) for p in points]
    )


def random_system(
    rng: np.random.Generator, n: int, mu: float | None = None, kind: str = "ellipsoid"
) -> ContactSystem:
    """n contacts at random points of a sphere or cylinder, random friction; capability:
    a random ellipsoid (well conditioned) or a random torque polytope."""
    shape = Sphere(0.04) if rng.uniform() < 0.5 else Cylinder()
    contacts = [
        PointContact(
            shape.project(rng.normal(size=3)), float(rng.uniform(0.2, 1.0) if mu is None else mu), L
        )
        for _ in range(n)
    ]
    from solvers.subproblems.contact_system import from_contacts

    if kind == "ellipsoid":
        A = []
        for _ in range(n):
            Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            A.append(np.diag(1.0 / rng.uniform(0.5, 2.0, 3)) @ Q.T)
        return from_contacts(contacts, "ellipsoid", A=np.array(A))
    B = [rng.normal(size=(4, 3)) * 0.05 for _ in range(n)]
    b = [np.full(4, rng.uniform(0.05, 0.2)) for _ in range(n)]
    return from_contacts(contacts, "torque", B=B, b=b)


def rotated(system_points: list[SurfacePoint], R: np.ndarray) -> list[SurfacePoint]:
    """Surface points rotated rigidly by R about the object's centre."""
    out = []
    for sp in system_points:
        out.append(
            SurfacePoint(
                position=R @ sp.position,
                normal=R @ sp.normal,
                t1=R @ sp.t1,
                t2=R @ sp.t2,
                shape_operator=R @ sp.shape_operator @ R.T,
                dn_ds=sp.dn_ds @ R.T,
                dt1_ds=sp.dt1_ds @ R.T,
                dt2_ds=sp.dt2_ds @ R.T,
                patch=sp.patch,
            )
        )
    return out

"""Grips sized for the pushes (solvers/society/grip.py): the closed-form squeeze of a ring of
fingertips, and the physics agreeing with the model: the weight-only grip slips under the
push the sized grip holds through."""

from __future__ import annotations

import numpy as np
import pytest

from robot_models.contact import PointContact
from robot_models.surfaces import Sphere
from solvers.society.actuation_agent import simulate_fingertips
from solvers.society.grip import GripSpec, grip_forces, push_loads
from solvers.society.holding import free_grip_system

R = 0.04  # [m]
CENTRE = np.array([0.0, 0.0, 0.3])
MASS, MU, G = 0.3, 0.5, 9.81


def _ring(k: int) -> tuple[Sphere, list[PointContact]]:
    T = np.eye(4)
    T[:3, 3] = CENTRE
    s = Sphere(R, pose=T)
    a = 2 * np.pi * np.arange(k) / k
    pts = np.stack([np.cos(a), np.sin(a), np.zeros(k)], axis=1)
    return s, [PointContact(s.project(p), MU, R) for p in pts]


def _grip(k: int, push: float):
    s, contacts = _ring(k)
    system = free_grip_system(contacts, None)
    load = np.array([0.0, 0.0, MASS * G, 0.0, 0.0, 0.0])  # the fingers carry the weight
    spec = GripSpec(1.0, 1.5, push)
    pushes = push_loads(MASS, push, s.pose[:3, :3])
    return s, contacts, grip_forces(system, contacts, [None] * k, None, load, pushes, spec)


def test_a_ring_of_fingertips_gets_the_closed_form_squeeze_for_the_pushes() -> None:
    """Three fingertips on the equator carry the weight tangentially. The worst push is
    along -z (the weight plus the push, m (g + a), shared by three), and a push along a
    finger's normal unloads it by its stiffness share; the sized normal force is the
    least that keeps every case inside the cones of mu / 1.5: at least 1.5 m (g + a) / (3
    mu), and more than the weight-only 1.5 m g / (3 mu)."""
    _, _, plain = _grip(3, 0.0)
    _, _, sized = _grip(3, 10.0)
    assert plain.pushes == 0 and sized.pushes == 6 and sized.pushes_held
    fn_weight = 1.5 * MASS * G / (3 * MU)
    np.testing.assert_allclose(plain.forces.forces[:, 0], fn_weight, rtol=1e-5)
    assert np.all(sized.forces.forces[:, 0] >= 1.5 * MASS * (G + 10.0) / (3 * MU) - 1e-5)
    np.testing.assert_allclose(sized.forces.forces[:, 0], sized.forces.forces[0, 0], rtol=1e-4)
    assert sized.forces.case_margin >= -1e-6


def _simulate(s: Sphere, contacts: list[PointContact], forces: np.ndarray):
    world = np.array([c.force_frame @ f for c, f in zip(contacts, forces, strict=True)])
    P = np.array([s.to_world(c.point.position) for c in contacts])
    N = (P - CENTRE) / R
    return simulate_fingertips(s, P, N, world, MU, mass=MASS)


@pytest.mark.slow
def test_in_physics_the_weight_only_grip_slips_and_the_sized_grip_holds() -> None:
    """The same three fingertips in MuJoCo with the default push (10 m/s^2 times the mass):
    the grip sized for the weight alone slips under the push along -z (it adds a weight
    the friction cannot carry), the grip sized for the pushes holds in all six."""
    s, contacts, plain = _grip(3, 0.0)
    weak = _simulate(s, contacts, plain.forces.forces)
    held = {d.direction: d.held for d in weak.directions}
    assert weak.status in ("slipped", "dropped") and not held.get("-z", False), weak.message
    _, _, sized = _grip(3, 10.0)
    strong = _simulate(s, contacts, sized.forces.forces)
    assert strong.status == "held", strong.message

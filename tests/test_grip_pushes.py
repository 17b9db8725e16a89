"""Grips sized for the pushes (solvers/society/grip.py): the closed-form squeeze of a ring of
fingertips, and the physics agreeing with the model: the weight-only grip slips under the
push the sized grip holds through."""

from __future__ import annotations

import json

import numpy as np
import pytest

import grasp_society as gs
from robot_models.contact import PointContact
from robot_models.surfaces import Sphere
from service.examples import examples_dir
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


def _three_points(mass: float | None, force_limit: float, push: float = 10.0) -> dict:
    req = json.loads((examples_dir() / "analysis_three_points.json").read_text())
    if mass is not None:
        req["object"]["mass"] = mass
    req["force_limit"] = force_limit
    req["grip"] = {"push_acceleration": push}
    return req


def test_an_analysis_reports_whether_and_how_much_of_the_push_the_grip_holds() -> None:
    """Three points 120 deg apart on a cylinder's waist carry 0.5 N up plus the weight:
    without a mass there is no push; with 0.1 kg and strong fingers the whole push is held
    (and the squeeze exceeds the weight-only one); with fingers of 2 N, which carry the
    load (1.48 N needs f_n >= 1.48 N at mu 0.5 / 1.5) but not the load plus an upward push
    of m a' (f_n = 1.48 + 0.1 a' <= 2: a' <= 5.2 m/s^2), the grip is sized for at most
    that part of the push, and the plan says so."""
    none = gs.analyze(_three_points(None, 50.0))
    assert none.forces.pushes_held is None and none.forces.push_sized is None
    strong = gs.analyze(_three_points(0.1, 50.0))
    weight_only = gs.analyze(_three_points(0.1, 50.0, push=0.0))
    assert strong.forces.holds and strong.forces.pushes_held is True
    assert strong.forces.push_sized == pytest.approx(10.0)
    assert weight_only.forces.pushes_held is None
    squeeze = [-float(np.dot(c.force, c.normal)) for c in (strong.contacts + weight_only.contacts)]
    assert min(squeeze[:3]) > max(squeeze[3:]) + 0.1
    weak = gs.analyze(_three_points(0.1, 2.0))
    assert weak.forces.holds and weak.forces.pushes_held is False
    assert 0.0 < weak.forces.push_sized <= 5.2 + 10.0 / 64
